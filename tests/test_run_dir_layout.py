"""The run directory's layout, as ``prehension_rs.run_dir`` names it: the files a run writes
are the ones the layout lists, a reader opens what a writer wrote, and the history writer and
reader agree (counts as integers, a count not measured as NaN, floats to the last bit)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from conftest import tiny_config
from prehension_rs import RunDirError, evolve
from prehension_rs.run_dir import (
    BEST_GENOMES_FILE,
    CHECKPOINT_FILE,
    CONFIG_FILE,
    FINAL_FITNESS_FILE,
    FINAL_POPULATION_FILE,
    HISTORY_COLUMNS,
    HISTORY_FILE,
    LOCK_FILE,
    SUMMARY_FILE,
    open_run,
    read_history,
    rep_dir_name,
)
from prehension_rs.run_dir.history import history_text
from prehension_rs.run_dir.layout import holds_results, replication_indices


def test_a_finished_run_holds_exactly_the_files_of_the_layout(tmp_path: Path) -> None:
    out = tmp_path / "run"
    evolve(tiny_config(generations=2, replications=2), out, progress=False)
    per_rep = [
        HISTORY_FILE,
        BEST_GENOMES_FILE,
        CHECKPOINT_FILE,
        FINAL_POPULATION_FILE,
        FINAL_FITNESS_FILE,
    ]
    expected = {CONFIG_FILE, LOCK_FILE, SUMMARY_FILE}
    for rep in (0, 1):
        expected |= {rep_dir_name(rep)} | {f"{rep_dir_name(rep)}/{n}" for n in per_rep}
    written = {p.relative_to(out).as_posix() for p in out.rglob("*")}
    assert written == expected
    assert rep_dir_name(1) == "rep_01"
    assert replication_indices(out) == (0, 1)
    assert holds_results(out)[0] == "rep_00/checkpoint.npz"
    assert holds_results(out)[-1] == SUMMARY_FILE

    run = open_run(out)
    assert run.replications == (0, 1)
    assert run.rep_dir(1) == out / "rep_01"
    best = np.load(out / "rep_01" / BEST_GENOMES_FILE)
    assert best.shape == (2, run.n_params)
    assert np.array_equal(run.best_genome(1), best[-1])


def test_a_directory_with_only_its_config_holds_no_results(tmp_path: Path) -> None:
    (tmp_path / CONFIG_FILE).write_text("", "utf-8")
    (tmp_path / rep_dir_name(0)).mkdir()
    assert holds_results(tmp_path) == []
    (tmp_path / rep_dir_name(0) / HISTORY_FILE).write_text("", "utf-8")
    assert holds_results(tmp_path) == ["rep_00/history.csv"]


def test_the_history_writer_and_reader_agree(tmp_path: Path) -> None:
    nan = float("nan")
    # generation, best, mean, worst, best-trial columns, evaluations, wall_s
    rows = [
        (0.0, 0.1 + 0.2, 1 / 3, 0.0, 0.25, 3.0, 1.0, 17.0, 0.012345678901234567, 20.0, 1.5),
        (1.0, 0.5, 0.25, 1e-300, 0.5, nan, nan, nan, math.inf, 36.0, 2.75),
    ]
    assert len(rows[0]) == len(HISTORY_COLUMNS)
    text = history_text(rows)
    assert text.splitlines()[0] == ",".join(HISTORY_COLUMNS)
    assert text.splitlines()[1].startswith("0,0.30000000000000004,0.3333333333333333,0.0,")
    path = tmp_path / HISTORY_FILE
    path.write_text(text, "utf-8")
    read = read_history(path)
    assert [r["generation"] for r in read] == [0, 1]
    assert isinstance(read[0]["best_held_trials"], int)
    for row, got in zip(rows, read):
        for name, value in zip(HISTORY_COLUMNS, row):
            assert (math.isnan(value) and math.isnan(got[name])) or got[name] == value, name


def test_open_run_refuses_a_directory_that_is_not_a_run(tmp_path: Path) -> None:
    with pytest.raises(RunDirError, match=r"it has no config\.toml"):
        open_run(tmp_path)
