"""``prehension-rs table RUN_DIR``: one row per replication, from its history and its best
genome evaluated again."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from conftest import tiny_config
from prehension_rs import Config, Evaluator, evolve
from prehension_rs.analysis import open_run
from prehension_rs.behaviour import record_behaviour
from prehension_rs.campaign import format_markdown, replication_table
from prehension_rs.cli import main
from prehension_rs.evolve import read_history


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("table") / "run"
    evolve(tiny_config(generations=3, replications=2), out, progress=False)
    return out


def run_config(run_dir: Path) -> str:
    return open_run(run_dir).config


def test_rows_come_from_the_history_and_a_new_evaluation(run_dir: Path) -> None:
    rows = replication_table(open_run(run_dir), threads=1)
    evaluator = Evaluator(Config(tiny_config(generations=3, replications=2)), 1)
    assert [r["replication"] for r in rows] == [0, 1]
    for row in rows:
        rep = row["replication"]
        history = read_history(run_dir / f"rep_{rep:02d}" / "history.csv")
        genome = np.load(run_dir / f"rep_{rep:02d}" / "best_genomes.npy")[-1]
        again = evaluator.evaluate_trials(genome[None, :])
        assert row["generations"] == 3 and row["of"] == 3
        assert row["best_f"] == history[-1]["best"] == row["f_again"] == again["total"][0]
        assert row["held"] == int(again["held"][0].sum())
        reached = [h["generation"] for h in history if h["best"] >= 0.9]
        assert row["first_09"] == (int(reached[0]) if reached else None)
        assert row["wall_h"] == history[-1]["wall_s"] / 3600
        assert row["success"] == (row["f_again"] >= 0.9 and row["held"] >= 15)
        classes = [b["strategy"] for b in record_behaviour(run_config(run_dir), genome, threads=1)]
        named = dict(part.rsplit(" ", 1) for part in row["strategy"].split(", "))
        assert {k: int(v) for k, v in named.items()} == Counter(classes)
    text = format_markdown(rows)
    assert text.splitlines()[2].startswith(f"| 0 | 3/3 | {rows[0]['best_f']:.5f} |")
    assert text.endswith(
        f"{sum(r['success'] for r in rows)} of 2 finished replications succeed "
        "(0 still running; the paper: 8 of 10)."
    )


def test_cli_table_prints_it(run_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["table", str(run_dir), "--threads", "1"]) == 0
    assert capsys.readouterr().out.strip() == format_markdown(
        replication_table(open_run(run_dir), threads=1)
    )
    assert main(["table", str(run_dir / "nothing")]) == 2
