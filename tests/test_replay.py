"""``prehension-rs replay``: the per-trial table of the genome it replays, and the trial
picked by name (``--trial best``, ``worst``, ``first-failed``) or by index."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import one_error_line, spy_replay_titles, tiny_config
from prehension_rs import Evaluator, evolve
from prehension_rs.analysis import open_run
from prehension_rs.cli import main
from prehension_rs.demo import champion, trial_table
from prehension_rs.trial_choice import (
    TRIAL_NAMES,
    format_trial_rows,
    parse_trial,
    pick_trial,
    trial_rows,
)


def rows(*trials: tuple[str, float]) -> list[dict[str, Any]]:
    """Rows of trial_rows with only what pick_trial reads: held ("yes"/"no"), trial_f."""
    return [{"trial": i, "held": h, "trial_f": f} for i, (h, f) in enumerate(trials)]


def test_best_is_the_held_trial_with_the_highest_score() -> None:
    # Trial 0 scores higher but did not hold; the first of the equal held ones wins.
    table = rows(("no", 0.9), ("yes", 0.5), ("yes", 0.7), ("yes", 0.7))
    assert pick_trial(table, "best") == 2
    assert pick_trial(rows(("no", 0.1), ("no", 0.3)), "best") == 1


def test_worst_is_the_lowest_trial_not_held() -> None:
    table = rows(("yes", 0.0), ("no", 0.4), ("no", 0.2), ("no", 0.2))
    assert pick_trial(table, "worst") == 2
    assert pick_trial(rows(("yes", 0.9), ("yes", 0.8)), "worst") == 1


def test_first_failed_is_the_first_trial_not_held_or_none() -> None:
    assert pick_trial(rows(("yes", 1.0), ("no", 0.9), ("no", 0.0)), "first-failed") == 1
    assert pick_trial(rows(("yes", 1.0), ("yes", 0.9)), "first-failed") is None
    assert pick_trial(rows(("yes", 1.0)), 0) == 0


@pytest.mark.parametrize("text", ["-1", "bestest", "1.5", ""])
def test_a_trial_is_an_index_or_a_name(text: str) -> None:
    assert [parse_trial(name) for name in TRIAL_NAMES] == list(TRIAL_NAMES)
    assert parse_trial("7") == 7
    with pytest.raises(ValueError, match="trial index"):
        parse_trial(text)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("replay") / "run"
    evolve(tiny_config(generations=2, replications=1), out, progress=False, threads=2)
    return out


def test_replay_prints_the_table_and_replays_the_trial_named(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = open_run(run_dir)
    expected = trial_rows(run.config, run.best_genome(0), threads=2)
    assert [r["trial_f"] for r in expected] == [
        r["trial_f"] for r in trial_table(run.config, run.best_genome(0), threads=2)
    ]
    assert [r["posture"] for r in expected] == [0, 1]
    f = Evaluator(run.config, 2).evaluate(run.best_genome(0)[None, :])[0]
    assert sum(r["f_share"] for r in expected) == pytest.approx(f, rel=1e-12)
    assert [round(2 * r["f_share"], 4) for r in expected] == [r["trial_f"] for r in expected]
    for name in ("worst", "best"):
        argv = ["replay", str(run_dir), "--trial", name, "--out", str(tmp_path), "--no-gif"]
        assert main(argv) == 0
        out = capsys.readouterr().out.splitlines()
        trial = pick_trial(expected, name)
        assert out[1].split()[:3] == ["trial", "object", "posture"]
        assert "share of F" in out[1] and "F of trial (0..1)" in out[1]
        table = out[2:4]
        assert [line.split()[0] for line in table] == ["0", "1"]
        assert [line.endswith("<- replayed") for line in table] == [t == trial for t in (0, 1)]
        assert f"wrote {tmp_path / f'replay_r00_t{trial:02d}_series.png'}" in out
    # The default is the best trial.
    assert main(["replay", str(run_dir), "--out", str(tmp_path / "d"), "--no-gif"]) == 0
    best = pick_trial(expected, "best")
    assert (tmp_path / "d" / f"replay_r00_t{best:02d}.glb").is_file()


def test_replay_by_index_still_works(run_dir: Path, tmp_path: Path) -> None:
    argv = ["replay", str(run_dir), "--trial", "1", "--out", str(tmp_path), "--no-gif"]
    assert main(argv) == 0
    assert (tmp_path / "replay_r00_t01.glb").is_file()


@pytest.mark.parametrize(
    ("value", "words"),
    [("bogus", ("--trial", "best, worst, first-failed")), ("2", ("--trial 2", "0..1"))],
)
def test_a_bad_trial_is_one_line(
    run_dir: Path, value: str, words: tuple[str, ...], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["replay", str(run_dir), "--trial", value, "--no-gif"]) == 2
    one_error_line(capsys, *words)


@pytest.fixture(scope="module")
def champion_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run directory holding the shipped champion as replication 0's best genome."""
    out = tmp_path_factory.mktemp("champion") / "run"
    (out / "rep_00").mkdir(parents=True)
    best = champion()
    (out / "config.toml").write_text(best.config.to_toml(), encoding="utf-8")
    np.save(out / "rep_00" / "best_genomes.npy", best.genome[None, :])
    return out


def test_first_failed_of_a_genome_that_holds_every_trial_is_one_line(
    champion_run: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["replay", str(champion_run), "--replication", "0", "--trial", "first-failed"]
    assert main([*argv, "--no-gif"]) == 2
    one_error_line(capsys, "all 18 trials", "--trial worst")


def test_format_marks_the_replayed_trial() -> None:
    table = [
        {
            "trial": t,
            "object": "sphere",
            "posture": t,
            "first_grasp_step": 190,
            "grasp_steps": "200/200",
            "longest_grasp_run": 200,
            "held": "yes",
            "lift_cm": 4.1,
            "trial_f": 1.0,
            "f_share": 0.5,
            "strategy": "cradled on the table",
        }
        for t in (0, 1)
    ]
    lines = format_trial_rows(table, mark=1).splitlines()
    assert not lines[1].endswith("<- replayed") and lines[2].endswith("<- replayed")
    assert lines[2].split()[:3] == ["1", "sphere", "1"]
    assert lines[2].split()[8:10] == ["1.0", "0.50000"]
    assert lines[2].endswith("  cradled on the table  <- replayed")


def test_the_titles_give_the_trials_score_and_its_share_of_f(
    run_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    titles = spy_replay_titles(monkeypatch)
    argv = ["replay", str(run_dir), "--trial", "1", "--out", str(tmp_path), "--no-gif"]
    assert main(argv) == 0
    run = open_run(run_dir)
    share = float(Evaluator(run.config, 1).evaluate_trials(run.best_genome(0)[None, :])[
        "fitness"
    ][0, 1])  # fmt: skip
    (title,) = titles
    assert f": F of trial {2 * share:.3f} of 1 (share of F {share:.4g}); grasp " in title


def test_the_animation_shows_the_grasp_close_up_under_a_whole_title(tmp_path: Path) -> None:
    from PIL import Image

    from prehension_rs import Config
    from prehension_rs.viz.animation import _object_style, animate_trial, trial_views

    best = champion()
    record = Evaluator(best.config, 2).record(best.genome, 14)
    scene = Config(best.config).to_dict()["scene"]
    views = trial_views(record, scene, _object_style("sphere", scene))
    hand, near = (np.max(hi - lo) for lo, hi in (views["hand"], views["workspace"]))
    assert near < 0.6 * hand  # zoomed onto the hand at the object
    lo, hi = views["workspace"]
    assert np.all((lo <= record["object_pose"][0, :3]) & (record["object_pose"][0, :3] <= hi))
    title = "a title long enough to have been cut at both edges of the figure " * 2
    gif = animate_trial(
        record, tmp_path / "a.gif", object_kind="sphere", scene=scene, title=title, every=300
    )
    with Image.open(gif) as image:
        frame = np.asarray(image.convert("L"), dtype=int)
    band = frame[:40]  # the title's rows
    assert band.min() < 128  # the title is drawn...
    assert band[:, :3].min() > 200 and band[:, -3:].min() > 200  # ...inside the frame
