"""benches/quick_hit_rate.py: a preset's hit rate over seeds, its champions re-evaluated."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from conftest import TESTS_DIR
from prehension_rs import Evaluator
from prehension_rs.analysis import open_run
from prehension_rs.evolve import read_history

SCRIPT = TESTS_DIR.parent / "benches" / "quick_hit_rate.py"
TINY = [
    "trials.count=2",
    "trials.steps=40",
    "trials.score_from_step=20",
    "evolution.population=6",
    "evolution.parents=2",
    "evolution.copies_per_parent=3",
    "evolution.generations=3",
]


def _bench() -> ModuleType:
    spec = importlib.util.spec_from_file_location("quick_hit_rate", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["quick_hit_rate"] = module
    spec.loader.exec_module(module)
    return module


def _argv(out: Path, *extra: str) -> list[str]:
    sets = [arg for item in TINY for arg in ("--set", item)]
    return ["--preset", "quick", "--seeds", "2", "--out", str(out), "--threads", "2", *sets, *extra]


def test_rows_are_the_champions_evaluated_again(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bench = _bench()
    out = tmp_path / "hits"
    assert bench.main(_argv(out, "--at", "2")) == 0
    text = capsys.readouterr().out
    assert "| seed | best F (re-evaluated) |" in text
    held_total = 0
    for seed in (0, 1):
        run = open_run(out / f"seed_{seed:02d}")
        best = np.load(run.rep_dir(0) / "best_genomes.npy")
        assert best.shape[0] == 3
        outcome = Evaluator(run.config, 2).evaluate_trials(best[[1, 2]])
        record = json.loads((out / f"seed_{seed:02d}.json").read_text(encoding="utf-8"))
        after_two, final = record["rows"]
        assert (after_two["generations"], final["generations"]) == (2, 3)
        assert final["fitness"] == float(outcome["total"][1])
        assert after_two["fitness"] == float(outcome["total"][0])
        assert final["held"] == int(outcome["held"][1].sum())
        rows = read_history(run.rep_dir(0) / "history.csv")
        assert final["wall_s"] == rows[-1]["wall_s"]
        line = f"| {seed} | {final['fitness']:.5f} | {final['held']}/2 |"
        assert line in text
        held_total += final["held"] >= 1
    assert f"\nhit rate: {held_total}/2 held >= 1 trial; median wall time " in text
    assert "after 2 generations: hit rate: " in text
    assert "load: 1-min load average " in text


def test_complete_runs_are_reused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bench = _bench()
    out = tmp_path / "hits"
    assert bench.main(_argv(out)) == 0
    first = capsys.readouterr().out
    before = (out / "seed_00" / "rep_00" / "history.csv").read_bytes()
    assert bench.main(_argv(out)) == 0
    again = capsys.readouterr().out
    assert (out / "seed_00" / "rep_00" / "history.csv").read_bytes() == before
    assert again == first  # the CPU share and load of the records saved when they ran
    (out / "seed_01.json").unlink()
    assert bench.main(_argv(out)) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.endswith("| ? |") for line in lines if line.startswith("| 1 |")] == [True]
    assert "| ? |" not in first


def test_hit_rate_counts_champions_that_hold() -> None:
    bench = _bench()
    rows = [{"held": h, "wall_s": w} for h, w in ((1, 60.0), (0, 240.0), (3, 125.0))]
    assert bench._summary("", rows) == (
        "hit rate: 2/3 held >= 1 trial; median wall time 2 min 05 s (range 1 min 00 s - 4 min 00 s)"
    )


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--seeds", "0"], "--seeds must be an integer >= 1"),
        (["--at", "2,x"], "--at must be comma-separated integers"),
        (["--at", "9"], "--at values must be in 1..3"),
        (["--set", "trials.count=nope"], "trials.count"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], needle: str
) -> None:
    bench = _bench()
    assert bench.main(_argv(tmp_path / "bad", *extra)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and needle in err[0], err
    assert not (tmp_path / "bad" / "seed_00").exists()


def test_the_first_generations_of_a_longer_run_are_the_shorter_run(tmp_path: Path) -> None:
    """What --at relies on: a run of G generations is the first G of a longer one."""
    bench = _bench()
    short, long = tmp_path / "short", tmp_path / "long"
    assert bench.main(_argv(short)) == 0
    assert bench.main([*_argv(long), "--set", "evolution.generations=5", "--at", "3"]) == 0
    for seed in (0, 1):
        a = np.load(short / f"seed_{seed:02d}" / "rep_00" / "best_genomes.npy")
        b = np.load(long / f"seed_{seed:02d}" / "rep_00" / "best_genomes.npy")
        assert a.shape[0] == 3 and b.shape[0] == 5
        assert np.array_equal(a, b[:3])
        short_row = json.loads((short / f"seed_{seed:02d}.json").read_text(encoding="utf-8"))
        long_rows = json.loads((long / f"seed_{seed:02d}.json").read_text(encoding="utf-8"))
        assert short_row["rows"][-1]["fitness"] == long_rows["rows"][0]["fitness"]
