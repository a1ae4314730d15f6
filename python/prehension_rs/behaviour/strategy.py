"""The strategy class of a trial, from its hold."""

from __future__ import annotations

from prehension_rs.behaviour.definitions import MOST

__all__ = ["STRATEGIES", "strategy"]

#: The strategy classes of :func:`strategy`.
STRATEGIES: tuple[str, ...] = (
    "lifted clear",
    "cradled on the table",
    "pinned",
    "flicked",
    "touched",
    "none",
)


def strategy(
    *,
    held: bool,
    object_touch_frac: float,
    object_table_frac: float,
    hand_table_frac: float,
    left_table: bool,
    in_hand_at_end: bool,
) -> str:
    """The strategy class of a trial (:data:`STRATEGIES`) from its hold: ``held`` (the core's
    outcome), the fractions of scored steps in which the object touches the hand, the object
    touches the table and the hand touches the table, whether the object ever left the
    table (its lowest point above ``LIFTED_M``) and whether it touches the hand at the end."""
    if held:
        return "cradled on the table" if hand_table_frac >= MOST else "lifted clear"
    if left_table and not in_hand_at_end:
        return "flicked"
    if object_touch_frac >= MOST and object_table_frac >= MOST:
        return "pinned"
    if object_touch_frac > 0:
        return "touched"
    return "none"
