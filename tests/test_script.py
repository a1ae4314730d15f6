"""The scripted ceiling (issue 12): `prehension-rs script` and the binding behind it."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from prehension_rs import _native
from prehension_rs.cli import main


def test_the_ceiling_holds_both_objects_and_scores_at_least_0_8() -> None:
    out = _native.run_ceiling(_native.Config().to_toml())
    assert out["fitness"].shape == (18,)
    assert float(np.sum(out["fitness"])) >= 0.8
    held = out["held"]
    assert held[0::2].sum() >= 6 and held[1::2].sum() >= 6  # spheres, cylinders
    # held means a run of at least 100 grasp steps and a grasp at the last step
    assert np.array_equal(held, (out["longest_grasp_run"] >= 100) & out["grasped_at_end"])
    assert np.all(out["grasp_steps"] >= out["longest_grasp_run"])
    first = out["first_grasp_step"]
    assert np.all((first >= 0) == (out["grasp_steps"] > 0))


def test_the_script_command_prints_and_writes_the_ceiling_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    table = tmp_path / "ceiling.csv"
    assert main(["script", "--csv", str(table)]) == 0
    text = capsys.readouterr().out
    assert "held in" in text and "F = " in text
    with open(table, encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 18
    assert [r["object"] for r in rows[:2]] == ["sphere", "cylinder"]
    total = sum(float(r["f_share"]) for r in rows)
    assert total >= 0.8
    assert f"F = {total:.4f}" in text


def test_the_literal_servo_speed_lowers_the_ceiling(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["script", "--set", "hand.max_velocity_rad_s=0.30"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("F = "))
    assert float(line.split()[2]) < 0.5


def test_the_script_replays_a_trial(tmp_path: Path) -> None:
    assert main(["script", "--replay", "2", "--out", str(tmp_path), "--no-gif"]) == 0
    for suffix in ("_series.png", "_snapshots.png", ".glb"):
        assert (tmp_path / f"script_t02{suffix}").stat().st_size > 0
    record = _native.record_ceiling(_native.Config().to_toml(), 2)
    assert record["grasp"].shape == (400,)
    scored = _native.run_ceiling(_native.Config().to_toml())["grasp_steps"][2]
    assert int(record["grasp"][200:].sum()) == int(scored)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["script", "--csv", "table.txt"], ".csv"),
        (["script", "--replay", "18"], "out of range"),
        (["script", "--set", "trials.count=19"], "trials.count"),
        (["script", "--replay", "-1"], "--replay"),
    ],
)
def test_bad_script_arguments_get_one_line_and_exit_2(
    argv: list[str], words: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("prehension-rs: error:") and "\n" not in err
    assert words in err


def test_the_ceiling_table_leaves_a_trial_never_grasped_without_a_first_step() -> None:
    from prehension_rs.ceiling import CEILING_COLUMNS, ceiling_csv, ceiling_rows, format_ceiling

    outcomes = {
        "fitness": np.array([0.25, 0.0]),
        "first_grasp_step": np.array([150, -1]),
        "grasp_steps": np.array([120, 0]),
        "longest_grasp_run": np.array([110, 0]),
        "held": np.array([True, False]),
    }
    doc = _native.Config().to_dict()
    rows = ceiling_rows(outcomes, doc)
    assert rows == [
        [0, "sphere", 150, 120, 110, True, 0.5, 0.25],
        [1, "cylinder", "", 0, 0, False, 0.0, 0.0],
    ]
    lines = format_ceiling(rows, outcomes).splitlines()
    assert lines[1].split() == ["0", "sphere", "150", "120", "110", "yes", "0.5000", "0.25000"]
    assert lines[2].split() == ["1", "cylinder", "0", "0", "no", "0.0000", "0.00000"]
    assert lines[-1] == "F = 0.2500 over 2 trials; held in 1/2"
    table = list(csv.reader(ceiling_csv(rows).splitlines()))
    assert table[0] == list(CEILING_COLUMNS)
    assert table[2][:3] == ["1", "cylinder", ""]
