"""The behaviour metrics (prehension_rs.behaviour) on scripted traces of known kinematics,
the strategy classes, and the ``behaviour`` command on a tiny run."""

from __future__ import annotations

import csv
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import one_error_line, tiny_config
from prehension_rs import evolve, load_config
from prehension_rs.behaviour import (
    BEHAVIOUR_COLUMNS,
    hand_speed,
    object_bottom,
    strategy,
    trial_behaviour,
    trial_geometry,
)
from prehension_rs.cli import main

PAPER = load_config("paper")
DT = 0.01
STEPS = 400
#: Hand speed profiles (m/s, steps 1..): a bell that slows down before its contact at step
#: 10, and one stopped by the impact at step 7 right after its peak.
BELL = 2.5 * np.array([0.0, 0.0, 0.2, 0.6, 1.0, 0.7, 0.4, 0.2, 0.1, 0.02])
IMPACT = 4.0 * np.array([0.0, 0.0, 0.2, 0.6, 0.9, 1.0, 0.1])


def scripted(
    profile: np.ndarray, *, hand_on_table: bool = True, held: bool = True
) -> tuple[dict[str, Any], Any]:
    """A trace of trial 0 (the sphere) of the paper's config: the palm moves along x at the
    speeds ``profile`` (steps 1..), then stops; it touches the table from the step after the
    profile, the object with its index finger from step 20; the object is lifted 3 cm at
    step 60 while the forearm twists by -80 degrees over steps 40-80 and the palm turns up;
    over the scored steps the thumb and index touch the object from opposite sides, the
    middle finger in half of them."""
    geo = trial_geometry(PAPER, 0)
    t = DT * np.arange(1, STEPS + 1)
    v = np.zeros(STEPS)
    v[1 : 1 + len(profile)] = profile
    contact = len(profile)  # the step of the profile's last sample: the contact step
    x = np.cumsum(v * DT)
    poses = np.zeros((STEPS, 27, 7))
    poses[:, :, 6] = 1.0  # identity orientations
    poses[:, :, 2] = geo.table_top_z_m + 0.30
    poses[:, geo.palm_link, 0] = x
    up = np.array([np.sin(np.pi / 4), 0.0, 0.0, np.cos(np.pi / 4)])  # +y of the palm to +z
    poses[60:, geo.palm_link, 3:] = up
    radius = 0.02
    obj = np.zeros((STEPS, 7))
    obj[:, 6] = 1.0
    obj[:, 0] = 0.3
    obj[:, 2] = geo.table_top_z_m + radius
    obj[60:, 2] += 0.03
    # The thumb's and index's last links on either side of the object (y), as it sits.
    thumb, index = geo.digit_tips[0][0], geo.digit_tips[1][0]
    poses[:, thumb, :3] = obj[:, :3] + [0.0, 0.03, 0.0]
    poses[:, index, :3] = obj[:, :3] + [0.0, -0.03, 0.0]
    q = np.zeros((STEPS, 27))
    q[:, :4] = np.radians(5.0) * t[:, None]  # shoulder and elbow at 5 deg/s
    twist, flexion = geo.joints["forearm_twist"], geo.joints["wrist_flexion"]
    q[:, twist] = np.radians(np.interp(np.arange(STEPS), [40, 80], [0.0, -80.0]))
    q[:, flexion] = np.radians(np.interp(np.arange(STEPS), [40, 80], [0.0, 10.0]))
    table = np.zeros((STEPS, 6), dtype=np.uint32)
    table[contact:, 5] = 3 if hand_on_table else 0
    if not hand_on_table:
        table[contact:200, 5] = 3
    touch = np.zeros((STEPS, 6), dtype=np.uint32)
    touch[20:, 1] = 2
    touch[200:, 0] = 1
    touch[200:300, 2] = 1
    record = {
        "time_s": t,
        "link_poses": poses,
        "joint_angles": q,
        "object_pose": obj,
        "sensors": np.zeros((STEPS, 21)),
        "motors": np.zeros((STEPS, 16)),
        "contacts": table + touch,
        "table_contacts": table,
        "object_contacts": touch,
        "object_table": np.arange(STEPS) < 60,
        "grasp": np.arange(STEPS) >= 60,
        "distance_m": np.zeros(STEPS),
        "outcome": {"fitness": 0.05, "held": held, "grasp_steps": 200},
    }
    return record, geo


def test_hand_speed_is_the_palm_origins_speed_over_each_step() -> None:
    record, geo = scripted(BELL)
    speed = hand_speed(record, geo.palm_link)
    assert np.isnan(speed[0])
    np.testing.assert_allclose(speed[1 : 1 + len(BELL)], BELL, rtol=1e-9, atol=1e-12)


def test_a_bell_shaped_reach_is_decelerated() -> None:
    m = trial_behaviour(*scripted(BELL))
    assert m["peak_speed_m_s"] == pytest.approx(2.5, rel=1e-9)
    assert m["peak_time_s"] == pytest.approx(0.06)  # step 5 ends at 0.06 s
    assert m["first_contact"] == "table"
    assert m["table_contact_s"] == pytest.approx(0.11)  # step 10
    assert m["table_arrival_frac"] == pytest.approx(0.1, rel=1e-9)
    assert m["table_step_frac"] == pytest.approx(0.02, rel=1e-9)
    assert m["decelerated"] is True
    assert m["reach_start_s"] == pytest.approx(0.03)  # step 2, the last at rest
    assert m["reach_end_s"] == pytest.approx(0.11)
    assert m["reach_duration_s"] == pytest.approx(0.08)
    assert m["object_contact_s"] == pytest.approx(0.21)  # step 20, the hand already still
    assert m["object_arrival_frac"] == pytest.approx(0.0, abs=1e-12)


def test_an_impact_stopped_reach_is_not_decelerated() -> None:
    m = trial_behaviour(*scripted(IMPACT))
    assert m["peak_speed_m_s"] == pytest.approx(4.0, rel=1e-9)
    assert m["peak_time_s"] == pytest.approx(0.07)  # step 6, just before the impact
    assert m["table_contact_s"] == pytest.approx(0.08)  # step 7
    assert m["table_arrival_frac"] == pytest.approx(1.0, rel=1e-9)
    assert m["table_step_frac"] == pytest.approx(0.1, rel=1e-9)
    assert m["decelerated"] is False
    assert m["reach_duration_s"] == pytest.approx(0.08 - 0.03)


def test_closing_lift_and_hold_of_the_scripted_trace() -> None:
    m = trial_behaviour(*scripted(BELL))
    # Phase 2: from the contact (step 10) to 0.3 s before the lift onset (step 60).
    assert m["lift_onset_s"] == pytest.approx(0.61)
    assert m["closing_start_s"] == pytest.approx(0.11)
    assert m["closing_end_s"] == pytest.approx(0.30)  # step 29
    assert m["closing_hand_speed_max_m_s"] == pytest.approx(0.0, abs=1e-12)
    assert m["closing_arm_joint_speed_mean_deg_s"] == pytest.approx(5.0, rel=1e-6)
    assert m["closing_arm_joint_speed_max_deg_s"] == pytest.approx(5.0, rel=1e-6)
    # Phase 3: the rotation from step 30 to step 110.
    assert m["lift_forearm_twist_deg"] == pytest.approx(-80.0)
    assert m["lift_wrist_flexion_deg"] == pytest.approx(10.0)
    assert m["lift_wrist_abduction_deg"] == pytest.approx(0.0)
    assert m["lift_palm_normal_z_change"] == pytest.approx(1.0)
    # The shoulder and elbow, at 5 deg/s over the 80 steps (0.8 s) of the window.
    for joint in ("shoulder_abduction", "shoulder_flexion", "shoulder_rotation", "elbow_flexion"):
        assert m[f"lift_{joint}_deg"] == pytest.approx(4.0, rel=1e-9)
    # The highest point: the 3 cm of the lift, first reached at step 60.
    assert m["peak_clearance_m"] == pytest.approx(0.03)
    assert m["peak_clearance_s"] == pytest.approx(0.61)
    # The hold.
    assert m["hold_table_touch_frac"] == 1.0
    assert m["hold_object_table_frac"] == 0.0
    assert m["hold_clearance_table_m"] == pytest.approx(0.03)
    assert m["hold_palm_normal_z"] == pytest.approx(1.0)
    assert (m["hold_touch_thumb"], m["hold_touch_index"], m["hold_touch_middle"]) == (1, 1, 0.5)
    assert m["hold_touch_ring"] == m["hold_touch_pinky"] == m["hold_touch_palm"] == 0
    assert m["hold_digits"] == "thumb+index+middle"
    assert m["hold_thumb_opposition_frac"] == 1.0
    assert m["strategy"] == "cradled on the table"
    assert trial_behaviour(*scripted(BELL, hand_on_table=False))["strategy"] == "lifted clear"


def test_the_object_moved_before_the_grasp() -> None:
    """The object's horizontal distance from its start at the first grasp step (60): a push
    of 3 cm along x and 4 cm along y over steps 30-50 is 5 cm, whatever it does after the
    grasp; none without a grasp."""
    record, geo = scripted(BELL)
    assert trial_behaviour(record, geo)["object_moved_at_grasp_m"] == 0.0
    obj = record["object_pose"]
    obj[30:, 0] += np.interp(np.arange(30, STEPS), [30, 50], [0.0, 0.03])
    obj[30:, 1] += np.interp(np.arange(30, STEPS), [30, 50], [0.0, 0.04])
    obj[61:, 1] += 0.2  # carried on after the grasp
    assert trial_behaviour(record, geo)["object_moved_at_grasp_m"] == pytest.approx(0.05)
    record["grasp"][55] = True  # an earlier grasp step, as the push goes on
    assert trial_behaviour(record, geo)["object_moved_at_grasp_m"] == pytest.approx(0.05)
    record["grasp"][40] = True  # half-way: (1.5, 2) cm
    assert trial_behaviour(record, geo)["object_moved_at_grasp_m"] == pytest.approx(0.025)
    record["grasp"][:] = False
    assert np.isnan(trial_behaviour(record, geo)["object_moved_at_grasp_m"])


def test_a_knock_that_drops_the_object_back_is_no_lift() -> None:
    """A knock lifts the object 1 cm for 0.49 s (steps 12-60), less than LIFT_MIN_S: the lift
    starts at the second rise (step 70), which lasts to the end; a knock of 0.5 s (steps
    12-61) is a lift."""
    record, geo = scripted(BELL)
    obj = record["object_pose"]
    obj[60:70, 2] -= 0.03  # the 3 cm lift starts at step 70...
    obj[12:61, 2] += 0.01  # ...after a 1 cm knock over steps 12-60
    m = trial_behaviour(record, geo)
    assert m["lift_onset_s"] == pytest.approx(0.71)  # step 70 ends at 0.71 s
    assert m["closing_end_s"] == pytest.approx(0.40)  # 0.3 s before it: step 39
    obj[61, 2] += 0.01
    assert trial_behaviour(record, geo)["lift_onset_s"] == pytest.approx(0.13)
    # A rise in the trial's last 0.49 s, even one that lasts to the end, is no lift.
    record, geo = scripted(BELL)
    record["object_pose"][60:351, 2] -= 0.03
    assert np.isnan(trial_behaviour(record, geo)["lift_onset_s"])
    record["object_pose"][350, 2] += 0.03
    assert trial_behaviour(record, geo)["lift_onset_s"] == pytest.approx(3.51)
    # The highest point is the lift's 3 cm, first at step 70.
    assert m["peak_clearance_s"] == pytest.approx(0.71)


def test_summary_of_the_holding_trials() -> None:
    """The summary spans the trials that hold the object (the bell and the impact reach,
    both cradled on the table), not one that does not."""
    from prehension_rs.behaviour_table import format_behaviour_summary

    bell = dict(trial_behaviour(*scripted(BELL)), object="sphere")
    impact = dict(trial_behaviour(*scripted(IMPACT)), object="sphere")
    dropped = dict(bell, held=False, strategy="none", peak_speed_m_s=9.0, object="cylinder")
    lines = format_behaviour_summary([bell, impact, dropped]).splitlines()
    assert lines[0].startswith("the 2 trials that hold the object")
    assert lines[0].endswith("1 of 2 reaches decelerated (arrival below 0.3 of the peak)")
    by_label = dict(tuple(p.strip() for p in line.strip().split("  ", 1)) for line in lines[1:])
    assert by_label["peak hand speed (m/s)"] == "2.50 to 4.00 (3.25)"
    assert by_label["lift: shoulder flexion (deg)"] == "4.0 to 4.0 (4.0)"
    assert by_label["lift: forearm twist (deg)"] == "-80.0 to -80.0 (-80.0)"
    assert by_label["object's highest point above the table (cm)"] == "3.0 to 3.0 (3.0)"
    assert format_behaviour_summary([dropped]) == "no trial holds the object"


def test_summary_has_a_column_per_held_object() -> None:
    """With both objects held, the summary gives every measure over all held trials and
    then over each object's: here the sphere's bell reach and the cylinder's impact."""
    from prehension_rs.behaviour_table import format_behaviour_summary

    bell = dict(trial_behaviour(*scripted(BELL)), object="sphere")
    impact = dict(trial_behaviour(*scripted(IMPACT)), object="cylinder")
    dropped = dict(bell, held=False, peak_speed_m_s=9.0)
    lines = format_behaviour_summary([bell, impact, dropped]).splitlines()
    assert lines[0].endswith("; sphere: 1 held, 1 decelerated; cylinder: 1 held, 0 decelerated")
    assert lines[1].split() == ["all", "(2)", "sphere", "(1)", "cylinder", "(1)"]
    by_label = {
        label: cells for label, *cells in (re.split(r"\s{2,}", x.strip()) for x in lines[2:])
    }
    assert by_label["peak hand speed (m/s)"] == [
        "2.50 to 4.00 (3.25)",
        "2.50 to 2.50 (2.50)",
        "4.00 to 4.00 (4.00)",
    ]
    assert by_label["lift: forearm twist (deg)"] == ["-80.0 to -80.0 (-80.0)"] * 3


def test_clearance_panel_clips_a_fall_off_the_table() -> None:
    """The clearance panel keeps the held object's 3 cm readable when another trial's
    object falls off the table: the fall is clipped at the floor, marked where it crosses
    it, and counted in the title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from prehension_rs.behaviour.figure import _FELL_BELOW_CM, _clearance_panel

    held = trial_behaviour(*scripted(BELL))
    record, geo = scripted(BELL)
    record["object_pose"][300:, 2] = geo.table_top_z_m - 3.0  # fell 3 m, off the edge
    fell = trial_behaviour(record, geo)
    rows = [dict(held, trial=0, object="sphere"), dict(fell, trial=1, object="cylinder")]
    fig, ax = plt.subplots()
    try:
        _clearance_panel(ax, rows, 4.0)
        bottom, top = ax.get_ylim()
        assert bottom == _FELL_BELOW_CM
        assert top == pytest.approx(1.1 * 3.0)  # the held object's 3 cm, and a margin
        assert "1 fell off the table" in ax.get_title()
        marks = [line for line in ax.get_lines() if line.get_marker() == "x"]
        assert len(marks) == 1
        assert marks[0].get_xdata()[0] == pytest.approx(record["time_s"][300])
        _clearance_panel(ax, rows[:1], 4.0)
        assert "fell" not in ax.get_title()
    finally:
        plt.close(fig)


def test_replay_series_plots_the_behaviour_hand_speed() -> None:
    """The time series of ``replay`` draws ``behaviour``'s hand speed (the palm link
    origin's), so its peak is the CSV's: the scripted bell's 2.5 m/s, although the digit
    tips, carried with the object, move otherwise."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from prehension_rs.viz._common import link_tree
    from prehension_rs.viz.geometry import _palm_link
    from prehension_rs.viz.time_series import _hand_speed_panel

    record, geo = scripted(BELL)
    names = [str(link["name"]) for link in link_tree()]
    assert _palm_link(names) == geo.palm_link
    renamed = [f"link_{i}" for i in range(len(names))]
    assert _palm_link(renamed) == 6  # a hand-made record without the palm: the hand's first
    with pytest.raises(ValueError, match="3 links have no palm link"):
        _palm_link(names[:3])
    fig, ax = plt.subplots()
    try:
        _hand_speed_panel(ax, record["time_s"], record, names)
        (line,) = ax.get_lines()
        drawn = np.asarray(line.get_ydata(), dtype=np.float64)
        np.testing.assert_array_equal(drawn, hand_speed(record, geo.palm_link))
        assert np.nanmax(drawn) == pytest.approx(2.5, rel=1e-9)
    finally:
        plt.close(fig)


def test_object_bottom_of_a_standing_and_a_lying_cylinder() -> None:
    cylinder = {"shape": "cylinder", "size_m": [0.02, 0.06]}
    standing = np.array([[0.0, 0.0, 0.5, np.sin(np.pi / 4), 0.0, 0.0, np.cos(np.pi / 4)]])
    lying = np.array([[0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 1.0]])  # body y, the axis, horizontal
    assert object_bottom(standing, cylinder)[0] == pytest.approx(0.5 - 0.03)
    assert object_bottom(lying, cylinder)[0] == pytest.approx(0.5 - 0.02)
    box = {"shape": "box", "size_m": [0.02, 0.04, 0.06]}
    assert object_bottom(lying, box)[0] == pytest.approx(0.5 - 0.03)


@pytest.mark.parametrize(
    ("case", "expected"),
    [
        ({"held": True, "hand_table_frac": 0.1}, "lifted clear"),
        ({"held": True, "hand_table_frac": 0.9}, "cradled on the table"),
        ({"left_table": True, "in_hand_at_end": False, "object_touch_frac": 0.3}, "flicked"),
        ({"object_touch_frac": 0.9, "object_table_frac": 0.9}, "pinned"),
        ({"object_touch_frac": 0.2, "object_table_frac": 0.9}, "touched"),
        ({}, "none"),
    ],
)
def test_strategy_classes(case: dict[str, Any], expected: str) -> None:
    base = {
        "held": False,
        "object_touch_frac": 0.0,
        "object_table_frac": 1.0,
        "hand_table_frac": 0.0,
        "left_table": False,
        "in_hand_at_end": False,
    }
    assert strategy(**{**base, **case}) == expected


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("behaviour") / "run"
    evolve(tiny_config(generations=1), out, progress=False, threads=1)
    return out


def test_behaviour_command_writes_csv_and_figure(
    tiny_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["behaviour", str(tiny_run), "--out", str(tmp_path), "--threads", "1"]) == 0
    with open(tmp_path / "behaviour_r00.csv", newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["trial"] for r in rows] == ["0", "1"]
    assert tuple(rows[0]) == BEHAVIOUR_COLUMNS
    assert (tmp_path / "behaviour_r00.png").stat().st_size > 10_000
    assert (tmp_path / "behaviour_r00.svg").is_file()
    printed = capsys.readouterr().out
    assert "strategy" in printed and "wrote" in printed


def test_behaviour_command_bad_input_is_one_line(
    tiny_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["behaviour", str(tmp_path / "missing")]) == 2
    one_error_line(capsys, "does not exist")
    assert main(["behaviour", str(tiny_run), "--replication", "3"]) == 2
    one_error_line(capsys, "no replication 3")
    assert main(["behaviour", str(tiny_run), "--replication", "-1"]) == 2
    one_error_line(capsys)


def test_behaviour_command_has_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["behaviour", "--help"]) == 0
    text = capsys.readouterr().out
    for option in ("RUN_DIR", "--replication", "--genome", "--out", "--set", "--threads"):
        assert option in text
