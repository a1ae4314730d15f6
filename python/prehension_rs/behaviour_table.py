"""The rows of :func:`prehension_rs.behaviour.record_behaviour` as a text table, one line
per trial, and a summary of the trials that hold the object (``prehension-rs behaviour``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Optional

from prehension_rs.behaviour.definitions import DECELERATED_BELOW
from prehension_rs.behaviour.summary import SUMMARY_MEASURES, held_by_object, held_summary

__all__ = ["format_behaviour", "format_behaviour_summary"]


def format_behaviour(rows: Sequence[Mapping[str, Any]]) -> str:
    """A header and one line per trial: the reach's peak and the speed at its first contact
    as a fraction of it, the stillness while closing, how far the object was moved before
    the grasp, the lift's twist, the object's highest point and the hold."""
    lines = [
        f"{'trial':>5} {'object':<8} {'peak m/s':>8} {'at s':>5} {'first':<6} {'arrive':>6} "
        f"{'close m/s':>9} {'arm deg/s':>9} {'moved cm':>8} {'twist':>6} {'top cm':>6} "
        f"{'table':>5} {'clear cm':>8} {'palm z':>6} {'oppose':>6}  digits / strategy"
    ]
    for r in rows:
        first = str(r["first_contact"])
        frac = r["object_arrival_frac"] if first.startswith("object") else r["table_arrival_frac"]
        lines.append(
            f"{r['trial']:>5} {r['object']:<8} {r['peak_speed_m_s']:>8.2f} "
            f"{r['peak_time_s']:>5.2f} {first[:6]:<6} {frac:>6.2f} "
            f"{r['closing_hand_speed_mean_m_s']:>9.3f} "
            f"{r['closing_arm_joint_speed_mean_deg_s']:>9.1f} "
            f"{100 * r['object_moved_at_grasp_m']:>8.1f} "
            f"{r['lift_forearm_twist_deg']:>6.0f} {100 * r['peak_clearance_m']:>6.1f} "
            f"{r['hold_table_touch_frac']:>5.2f} "
            f"{100 * r['hold_clearance_table_m']:>8.2f} {r['hold_palm_normal_z']:>6.2f} "
            f"{r['hold_thumb_opposition_frac']:>6.2f}  {r['hold_digits']} / {r['strategy']}"
        )
    return "\n".join(lines)


def format_behaviour_summary(rows: Sequence[Mapping[str, Any]]) -> str:
    """Over the held trials: the range and median of the reach, the closing, the lift's
    rotation (from ``LIFT_LEAD_S`` before the lift onset to ``LIFT_LAG_S`` after it) and the
    hold (:func:`held_summary`), and how many reaches arrive decelerated; one line each.
    When the held trials have more than one object (a row's ``object``), a column per
    object follows the one of all held trials (the objects in the order of their first
    trial), since a genome may move differently with each (e.g. lift the sphere with the
    shoulder, the cylinder with the elbow)."""
    summary = held_summary(rows)
    n = summary["held"]
    if not n:
        return "no trial holds the object"
    head = (
        f"the {n} trials that hold the object, range (median); {summary['decelerated']} of "
        f"{n} reaches decelerated (arrival below {DECELERATED_BELOW} of the peak)"
    )
    columns = [("all", summary)]
    per_object = [(o, c) for o, _, c in held_by_object(rows) if c["held"]]
    if len(per_object) > 1:
        columns += per_object
        head += "; " + "; ".join(
            f"{o}: {c['held']} held, {c['decelerated']} decelerated" for o, c in columns[1:]
        )
    width = max(len(label) for label, _, _, _ in SUMMARY_MEASURES)
    lines = [head]
    cells: list[list[str]] = [
        [_span(c["measures"][col], fmt) for _, c in columns] for _, col, _, fmt in SUMMARY_MEASURES
    ]
    if len(columns) == 1:
        for (label, _, _, _), (cell,) in zip(SUMMARY_MEASURES, cells):
            lines.append(f"  {label:<{width}}  {cell}")
        return "\n".join(lines)
    names = [f"{name} ({c['held']})" for name, c in columns]
    wide = max(len(x) for x in [*names, *(cell for row in cells for cell in row)])
    lines.append(f"  {'':<{width}}  " + "  ".join(f"{x:<{wide}}" for x in names).rstrip())
    for (label, _, _, _), row in zip(SUMMARY_MEASURES, cells):
        lines.append(f"  {label:<{width}}  " + "  ".join(f"{x:<{wide}}" for x in row).rstrip())
    return "\n".join(lines)


def _span(span: Optional[tuple[float, float, float]], fmt: str) -> str:
    """``lo to hi (median)`` in ``fmt``; ``-`` for a measure defined in none of the trials."""
    if span is None:
        return "-"
    lo, hi, mid = span
    return f"{lo:{fmt}} to {hi:{fmt}} ({mid:{fmt}})"
