"""``prehension-rs table RUN_DIR``: one row per replication, from its history and its best
genome evaluated again."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from conftest import tiny_config
from prehension_rs import Config, Evaluator, RunDirError, evolve
from prehension_rs.analysis import open_run
from prehension_rs.behaviour import SUMMARY_MEASURES, held_by_object, record_behaviour
from prehension_rs.campaign import format_behaviour_markdown, format_markdown, replication_table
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


def test_behaviour_rows_are_the_medians_over_the_held_trials(run_dir: Path) -> None:
    """The table's cells against the traces of each best genome, one row per replication
    and object. The tiny run's genomes hold nothing, so this checks the rows, the held
    counts and the empty cells; the values of held trials are checked on made-up rows
    below."""
    rows = replication_table(open_run(run_dir), threads=1)
    lines = format_behaviour_markdown(rows).splitlines()
    head = [c.strip() for c in lines[0].strip("|").split("|")]
    expected = []
    for row in rows:
        genome = np.load(run_dir / f"rep_{row['replication']:02d}" / "best_genomes.npy")[-1]
        trials = record_behaviour(run_config(run_dir), genome, threads=1)
        for name in ("sphere", "cylinder"):  # the tiny config's two trials, in trial order
            expected.append((row["replication"], name, [t for t in trials if t["object"] == name]))
    assert len(lines) == 2 + len(expected) + 2
    for (rep, name, mine), line in zip(expected, lines[2:]):
        cells = dict(zip(head, (c.strip() for c in line.strip("|").split("|"))))
        held = [t for t in mine if t["held"]]
        assert (cells["replication"], cells["object"]) == (str(rep), name)
        assert cells["trials held"] == f"{len(held)}/{len(mine)}"
        peak = [t["peak_speed_m_s"] for t in held]
        assert cells["peak hand speed (m/s)"] == (f"{np.median(peak):.2f}" if held else "-")
        top = [100 * t["peak_clearance_m"] for t in held]
        highest = "object's highest point above the table (cm)"
        assert cells[highest] == (f"{np.median(top):.1f}" if held else "-")
        slowed = sum(bool(t["decelerated"]) for t in held)
        assert cells["reaches decelerated"] == (f"{slowed}/{len(held)}" if held else "-")
    assert lines[-1].startswith("Medians over the trials each best genome holds, per object")


def test_behaviour_table_of_a_made_up_replication() -> None:
    """Known values: two sphere trials held and one dropped, one cylinder trial held; the
    medians are over each object's held trials."""
    trial = {column: 0.0 for _, column, _, _ in SUMMARY_MEASURES}
    trials = [
        dict(trial, held=True, decelerated=True, peak_speed_m_s=1.0, peak_clearance_m=0.02),
        dict(trial, held=True, decelerated=False, peak_speed_m_s=2.0, peak_clearance_m=0.04),
        dict(trial, held=False, decelerated=True, peak_speed_m_s=9.0, peak_clearance_m=0.5),
        dict(trial, held=True, decelerated=False, peak_speed_m_s=4.0, peak_clearance_m=0.1),
    ]
    for t, name in zip(trials, ("sphere", "sphere", "sphere", "cylinder")):
        t["object"] = name
    trials[0]["lift_shoulder_flexion_deg"] = 7.0
    trials[1]["lift_shoulder_flexion_deg"] = float("nan")  # defined in one held trial only
    for t, moved in zip(trials, (0.1, 0.3, 0.9, 0.5)):
        t["object_moved_at_grasp_m"] = moved
    row = {"replication": 4, "behaviour": held_by_object(trials)}
    lines = format_behaviour_markdown([row]).splitlines()
    assert lines[2].startswith(
        "| 4 | sphere | 2/3 | 1/2 | 1.50 | 0.000 | 20.0 | 7.0 | 0.0 | 0.0 | 0.0 | 3.0 |"
    )
    assert lines[3].startswith(
        "| 4 | cylinder | 1/1 | 0/1 | 4.00 | 0.000 | 50.0 | 0.0 | 0.0 | 0.0 | 0.0 | 10.0 |"
    )
    # One object held, the other not: the dropped one has its row, with only its count.
    half = {"replication": 5, "behaviour": held_by_object(trials[2:])}
    assert format_behaviour_markdown([half]).splitlines()[2:4] == [
        "| 5 | sphere | 0/1 | - |" + " - |" * 11,
        "| 5 | cylinder | 1/1 | 0/1 | 4.00 | 0.000 | 50.0 | 0.0 | 0.0 | 0.0 | 0.0 | 10.0 | 0.0 "
        "| 0.00 | 0.00 |",
    ]
    # Rows that name no object (bare trial_behaviour rows) make one unnamed group.
    bare = [{k: v for k, v in t.items() if k != "object"} for t in trials]
    assert [(o, n, s["held"]) for o, n, s in held_by_object(bare)] == [("", 4, 3)]
    unnamed = format_behaviour_markdown([{"replication": 6, "behaviour": held_by_object(bare)}])
    assert unnamed.splitlines()[2].startswith("| 6 | - | 3/4 | 1/3 | 2.00 |")


def test_the_table_says_which_replications_ran_their_trials_in_which_order(
    tmp_path: Path,
) -> None:
    """A run resumed with another ``evolution.trial_order`` for its later replications: each
    row has the order its checkpoint records, and a line under the table names them."""
    config = tiny_config(generations=2, replications=1)
    config["evolution"]["early_stop"] = True
    out = tmp_path / "run"
    evolve(config, out, progress=False)
    config["evolution"].update(replications=2, trial_order="parent_weakest_first")
    evolve(config, out, progress=False, resume=True)
    rows = replication_table(open_run(out), threads=1)
    assert [r["trial_order"] for r in rows] == ["trial", "parent_weakest_first"]
    assert format_markdown(rows).splitlines()[-1] == (
        "Trials run in trial order in replication 0; their parent's weakest first in "
        "replication 1 (`evolution.trial_order`: the same selection and best genomes, fewer "
        "trials simulated, so wall times differ)."
    )
    # A checkpoint that records an order no version writes is refused by name.
    checkpoint = out / "rep_01" / "checkpoint.npz"
    with np.load(checkpoint) as data:
        arrays = {key: data[key] for key in data.files}
    np.savez(checkpoint, **dict(arrays, trial_order=np.array("sideways")))
    with pytest.raises(RunDirError) as raised:
        open_run(out).trial_order(1)
    assert str(raised.value) == (
        f"checkpoint {str(checkpoint)!r} records the trial order 'sideways', none of trial, "
        "parent_weakest_first"
    )
    made_up = [dict(rows[0], replication=k) for k in (0, 1, 2, 5)]
    made_up += [dict(rows[1], replication=k) for k in (3, 4)]
    assert (
        format_markdown(made_up)
        .splitlines()[-1]
        .startswith(
            "Trials run in trial order in replications 0-2, 5; their parent's weakest first in "
            "replications 3-4 ("
        )
    )


def test_cli_table_prints_it(run_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["table", str(run_dir), "--threads", "1"]) == 0
    rows = replication_table(open_run(run_dir), threads=1)
    assert capsys.readouterr().out.strip() == (
        format_markdown(rows) + "\n\n" + format_behaviour_markdown(rows)
    )
    assert main(["table", str(run_dir / "nothing")]) == 2
