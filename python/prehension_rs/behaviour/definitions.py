"""The thresholds and names the behaviour's definitions are made of (the package docs of
:mod:`prehension_rs.behaviour` say where each one enters)."""

from __future__ import annotations

__all__ = [
    "ARM_STILL",
    "DECELERATED_BELOW",
    "LIFTED_M",
    "LIFT_JOINTS",
    "LIFT_LAG_S",
    "LIFT_LEAD_S",
    "LIFT_MIN_S",
    "MOST",
    "ONSET_FRACTION",
    "TOUCH_PARTS",
]

#: An arrival speed below this fraction of the peak is a decelerated reach (the paper's).
DECELERATED_BELOW = 0.3
#: The reach starts and ends where the hand's speed crosses this fraction of its peak.
ONSET_FRACTION = 0.05
#: The object is off the table once its lowest point is this far above the table top, m.
LIFTED_M = 0.005
#: A lift keeps the object off the table at least this long, s: a knock that drops it back
#: sooner is no lift, nor is a rise in the trial's last LIFT_MIN_S.
LIFT_MIN_S = 0.5
#: The lift's rotation is measured from this long before the lift onset, s...
LIFT_LEAD_S = 0.3
#: ...to this long after it, s.
LIFT_LAG_S = 0.5
#: A hold measure counts as "most scored steps" from this fraction.
MOST = 0.5

#: The touch parts, the order of the trace's contact columns.
TOUCH_PARTS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "pinky", "palm")
#: The arm's joints whose stillness phase 2 measures (A-D)...
ARM_STILL: tuple[str, ...] = (
    "shoulder_abduction",
    "shoulder_flexion",
    "shoulder_rotation",
    "elbow_flexion",
)
#: ...and the joints whose rotation the lift measures: all seven of the arm (A-G), since
#: a lift may come from the shoulder and elbow (the paper's "the arm rotates") as well as
#: from the forearm and wrist.
LIFT_JOINTS: tuple[str, ...] = (
    *ARM_STILL,
    "forearm_twist",
    "wrist_flexion",
    "wrist_abduction",
)
