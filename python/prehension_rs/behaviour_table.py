"""The rows of :func:`prehension_rs.behaviour.record_behaviour` as a text table, one line
per trial, and a summary of the trials that hold the object (``prehension-rs behaviour``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from prehension_rs.behaviour.definitions import DECELERATED_BELOW, LIFT_JOINTS

__all__ = ["format_behaviour", "format_behaviour_summary"]

#: The strategies of a trial that holds the object.
_HOLDING = ("lifted clear", "cradled on the table")
#: The summary's lines: a label, the column, the factor to the label's unit and the format.
_SUMMARY: tuple[tuple[str, str, float, str], ...] = (
    ("peak hand speed (m/s)", "peak_speed_m_s", 1.0, ".2f"),
    ("its time (s)", "peak_time_s", 1.0, ".2f"),
    ("closing: mean hand speed (m/s)", "closing_hand_speed_mean_m_s", 1.0, ".3f"),
    ("closing: mean arm joint speed A-D (deg/s)", "closing_arm_joint_speed_mean_deg_s", 1.0, ".1f"),
    ("lift onset (s)", "lift_onset_s", 1.0, ".2f"),
    *((f"lift: {j.replace('_', ' ')} (deg)", f"lift_{j}_deg", 1.0, ".1f") for j in LIFT_JOINTS),
    ("lift: palm normal z change", "lift_palm_normal_z_change", 1.0, ".2f"),
    ("object's highest point above the table (cm)", "peak_clearance_m", 100.0, ".1f"),
    ("hold: object above the table (cm)", "hold_clearance_table_m", 100.0, ".1f"),
    ("hold: object above the hand's lowest point (cm)", "hold_clearance_hand_m", 100.0, ".1f"),
    ("hold: palm normal z", "hold_palm_normal_z", 1.0, ".2f"),
    ("hold: hand on the table (fraction of steps)", "hold_table_touch_frac", 1.0, ".2f"),
)


def format_behaviour(rows: Sequence[Mapping[str, Any]]) -> str:
    """A header and one line per trial: the reach's peak and the speed at its first contact
    as a fraction of it, the stillness while closing, the lift's twist, the object's highest
    point and the hold."""
    lines = [
        f"{'trial':>5} {'object':<8} {'peak m/s':>8} {'at s':>5} {'first':<6} {'arrive':>6} "
        f"{'close m/s':>9} {'arm deg/s':>9} {'twist':>6} {'top cm':>6} {'table':>5} "
        f"{'clear cm':>8} {'palm z':>6} {'oppose':>6}  digits / strategy"
    ]
    for r in rows:
        first = str(r["first_contact"])
        frac = r["object_arrival_frac"] if first.startswith("object") else r["table_arrival_frac"]
        lines.append(
            f"{r['trial']:>5} {r['object']:<8} {r['peak_speed_m_s']:>8.2f} "
            f"{r['peak_time_s']:>5.2f} {first[:6]:<6} {frac:>6.2f} "
            f"{r['closing_hand_speed_mean_m_s']:>9.3f} "
            f"{r['closing_arm_joint_speed_mean_deg_s']:>9.1f} "
            f"{r['lift_forearm_twist_deg']:>6.0f} {100 * r['peak_clearance_m']:>6.1f} "
            f"{r['hold_table_touch_frac']:>5.2f} "
            f"{100 * r['hold_clearance_table_m']:>8.2f} {r['hold_palm_normal_z']:>6.2f} "
            f"{r['hold_thumb_opposition_frac']:>6.2f}  {r['hold_digits']} / {r['strategy']}"
        )
    return "\n".join(lines)


def format_behaviour_summary(rows: Sequence[Mapping[str, Any]]) -> str:
    """Over the trials that hold the object (strategy "lifted clear" or "cradled on the
    table"): the range and median of the reach, the closing, the lift's rotation (from
    ``LIFT_LEAD_S`` before the lift onset to ``LIFT_LAG_S`` after it) and the hold, and how
    many reaches arrive decelerated; one line each."""
    holding = [r for r in rows if r["strategy"] in _HOLDING]
    if not holding:
        return "no trial holds the object"
    decelerated = sum(bool(r["decelerated"]) for r in holding)
    lines = [
        f"the {len(holding)} trials that hold the object, range (median); "
        f"{decelerated} of {len(holding)} reaches decelerated (arrival below "
        f"{DECELERATED_BELOW} of the peak)"
    ]
    width = max(len(label) for label, _, _, _ in _SUMMARY)
    for label, column, unit, fmt in _SUMMARY:
        values = unit * np.array([float(r[column]) for r in holding])
        values = values[np.isfinite(values)]
        if values.size == 0:
            lines.append(f"  {label:<{width}}  -")
            continue
        lo, hi, mid = values.min(), values.max(), float(np.median(values))
        lines.append(f"  {label:<{width}}  {lo:{fmt}} to {hi:{fmt}} ({mid:{fmt}})")
    return "\n".join(lines)
