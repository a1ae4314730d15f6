"""A summary of a genome's held trials: the range and median of each measure that compares
with the paper's three phases, and how many reaches arrive decelerated."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Optional

import numpy as np

from prehension_rs.behaviour.definitions import LIFT_JOINTS

__all__ = ["SUMMARY_MEASURES", "held_by_object", "held_summary"]

#: The summarised measures: a label, the column, the factor to the label's unit and the
#: format of a value.
SUMMARY_MEASURES: tuple[tuple[str, str, float, str], ...] = (
    ("peak hand speed (m/s)", "peak_speed_m_s", 1.0, ".2f"),
    ("its time (s)", "peak_time_s", 1.0, ".2f"),
    ("closing: mean hand speed (m/s)", "closing_hand_speed_mean_m_s", 1.0, ".3f"),
    ("closing: mean arm joint speed A-D (deg/s)", "closing_arm_joint_speed_mean_deg_s", 1.0, ".1f"),
    ("grasp: object moved from its start (cm)", "object_moved_at_grasp_m", 100.0, ".1f"),
    ("lift onset (s)", "lift_onset_s", 1.0, ".2f"),
    *((f"lift: {j.replace('_', ' ')} (deg)", f"lift_{j}_deg", 1.0, ".1f") for j in LIFT_JOINTS),
    ("lift: palm normal z change", "lift_palm_normal_z_change", 1.0, ".2f"),
    ("object's highest point above the table (cm)", "peak_clearance_m", 100.0, ".1f"),
    ("hold: object above the table (cm)", "hold_clearance_table_m", 100.0, ".1f"),
    ("hold: object above the hand's lowest point (cm)", "hold_clearance_hand_m", 100.0, ".1f"),
    ("hold: palm normal z", "hold_palm_normal_z", 1.0, ".2f"),
    ("hold: hand on the table (fraction of steps)", "hold_table_touch_frac", 1.0, ".2f"),
)


def held_summary(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Over the held trials of ``rows`` (of :func:`record_behaviour`): ``held`` (how many),
    ``decelerated`` (how many of their reaches arrive decelerated) and ``measures``: for
    each column of :data:`SUMMARY_MEASURES`, ``(min, max, median)`` in the label's unit
    over the trials where it is defined, or None where it is defined in none."""
    held = [r for r in rows if r["held"]]
    measures: dict[str, Optional[tuple[float, float, float]]] = {}
    for _, column, unit, _ in SUMMARY_MEASURES:
        values = unit * np.array([float(r[column]) for r in held], dtype=np.float64)
        values = values[np.isfinite(values)]
        measures[column] = (
            (float(values.min()), float(values.max()), float(np.median(values)))
            if values.size
            else None
        )
    return {
        "held": len(held),
        "decelerated": sum(bool(r["decelerated"]) for r in held),
        "measures": measures,
    }


def held_by_object(rows: Sequence[Mapping[str, Any]]) -> list[tuple[str, int, dict[str, Any]]]:
    """Per object of ``rows`` (a row's ``object``; rows without one count as one unnamed
    object ``""``), in the order of its first trial: the object, its number of trials and
    the :func:`held_summary` of its trials. A genome may move differently with each object
    (lift the sphere with the shoulder, the cylinder with the elbow), which a summary over
    both would blur."""
    names = list(dict.fromkeys(str(r.get("object", "")) for r in rows))
    out = []
    for name in names:
        mine = [r for r in rows if str(r.get("object", "")) == name]
        out.append((name, len(mine), held_summary(mine)))
    return out
