"""``prehension-rs demo``: the champion shipped in the package, replayed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import TESTS_DIR
from prehension_rs import Evaluator
from prehension_rs.analysis import open_run
from prehension_rs.cli import main
from prehension_rs.demo import champion, trial_table

ROOT = TESTS_DIR.parent


def test_the_shipped_champion_is_the_campaigns_best_genome_under_its_config() -> None:
    best = champion()
    run = open_run(ROOT / "results" / "paper")
    np.testing.assert_array_equal(best.genome, run.best_genome(0))
    genes = best.genome[None, :]
    assert Evaluator(best.config).evaluate(genes)[0] == Evaluator(run.config).evaluate(genes)[0]


def test_trial_table_is_the_evaluation_of_each_trial() -> None:
    best = champion()
    rows = trial_table(best.config, best.genome, threads=2)
    out = Evaluator(best.config, 2).evaluate_trials(best.genome[None, :])
    assert [r["trial"] for r in rows] == list(range(18))
    assert [r["object"] for r in rows] == ["sphere", "cylinder"] * 9
    assert [r["held"] == "yes" for r in rows] == list(out["held"][0])
    assert [r["first_grasp_step"] for r in rows] == list(out["first_grasp_step"][0])
    assert [r["grasp_steps"] for r in rows] == [f"{g}/200" for g in out["grasp_steps"][0]]
    assert [r["trial_f"] for r in rows] == [round(18 * f, 4) for f in out["fitness"][0]]
    # The campaign's champion cradles the object on the table in every trial
    # (results/paper/figs/behaviour_r00.csv).
    assert {r["strategy"] for r in rows} == {"cradled on the table"}


@pytest.mark.slow
def test_demo_prints_the_table_and_writes_the_replay(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["demo", "--out", str(tmp_path / "d"), "--no-gif", "--trial", "3"]) == 0
    lines = capsys.readouterr().out.splitlines()
    f = Evaluator(champion().config).evaluate(champion().genome[None, :])[0]
    assert f"F = {f:.5f}" in lines[0]
    assert lines[1].split()[:2] == ["trial", "object"]
    assert len([line for line in lines if line.split()[:1] == ["3"]]) == 1
    for name in ("champion_t03_series.png", "champion_t03_snapshots.png", "champion_t03.glb"):
        assert (tmp_path / "d" / name).stat().st_size > 1000
    assert not (tmp_path / "d" / "champion_t03.gif").exists()
    report = (tmp_path / "d" / "report.html").read_text("utf-8")
    assert "the champion, trial 3 (cylinder)" in report and 'id="viewer"' in report
    assert main(["demo", "--out", str(tmp_path / "d"), "--trial", "18"]) == 2
