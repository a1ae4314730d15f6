"""The behaviour of a trial measured from its recorded trace: the reach, the arm's stillness
while the fingers close, the rotation of the lift, the hold, and a strategy class (the
paper's three phases, Figure 6, in numbers).

Everything here is numpy over what ``Evaluator.record`` returns (link poses, joint angles,
sensors, contact points per touch part with the table and with the object, the object's
pose); the physics runs only in the core. The definitions, with ``t[i]`` the end of control
step ``i`` and ``dt`` one control step:

- **hand**: the origin of the palm's link (``scene.palm_link``, the wrist's centre, where a
  human reaching study puts its wrist marker): a rigid point of the hand, so the fingers'
  own motion does not count as the arm's. Its **speed** at ``t[i]`` is its mean speed over
  step ``i``, ``|p[i] - p[i-1]| / (t[i] - t[i-1])`` (none at step 0, whose start pose is not
  recorded).
- **contact**: the first step at which a touch part (hand and wrist) begins to touch the
  object (``object_contacts``) or the table (``table_contacts``), from step 1 on (a contact
  already there after step 0, a posture that starts against the object, ends no reach); the
  first of the two ends the reach. The **arrival speed** at a contact is the speed over the
  step before the contact step (the contact step's own speed already includes the impact);
  as a fraction of the peak, below :data:`DECELERATED_BELOW` means the hand had slowed down
  before it arrived (the paper's phase 1), above it that the contact stopped it.
  ``*_step_frac`` is the contact step's own speed over the peak (the drop the impact made).
- **reach**: the peak speed and its time over the steps up to the first contact (without a
  contact, over the unscored steps); the reach starts at the last sample below
  :data:`ONSET_FRACTION` of the peak before it (0 if none: the hand starts at rest) and ends
  at the first contact or at the first sample after the peak below that fraction, whichever
  comes first.
- **object moved at the grasp**: the horizontal distance of the object's centre at the
  first grasp step (scored or not) from where it was after step 0: how far the hand pushed
  or swept it along the table before grasping it (none if it never grasps it).
- **lift onset**: the first step after the reach's end at which the object's lowest point
  rises more than :data:`LIFTED_M` above the table top and stays there for at least
  :data:`LIFT_MIN_S` (none if never): a knock that drops the object back sooner starts no
  lift, nor does a rise in the trial's last :data:`LIFT_MIN_S`.
- **closing window** (phase 2): from the reach's end to :data:`LIFT_LEAD_S` before the lift
  onset, where the lift's rotation starts (to the end of the trial without a lift): touch
  on, fingers closing, the arm expected still. Over it: the hand's mean and maximum speed,
  the mean and maximum absolute joint speed of the arm's transport joints A-D (shoulder and
  elbow; the forearm and wrist may turn the hand onto the object: the forearm twist's change
  is its own column), and the mean finger flexion (hand proprioception, 0 open, 1 closed) at
  its start and end.
- **lift rotation** (phase 3): the change of each of the arm's seven joint angles (shoulder
  and elbow A-D, forearm twist E, wrist flexion F and abduction G), and of the palm normal's
  z, from :data:`LIFT_LEAD_S` before the lift onset to :data:`LIFT_LAG_S` after it (clipped
  to the trial).
- **highest point**: the object's highest clearance above the table over the whole trial
  (its lowest point, as in the hold) and the time it is first reached: a steady lift peaks
  near the hold's clearance, a jerk, a toss or a bounce rises well above it.
- **hold** (the scored steps, ``trials.score_from_step`` on): the fraction of steps in which
  the hand touches the table; the object's clearance above the table (its lowest point, from
  its pose and shape) and above the hand's lowest point (the lowest point of every collider
  of the touch parts' links, from their poses and shapes: positive means the object lies
  above the hand's bottom, carried from below), means over the steps; the palm normal's z
  (the palm faces +y of its link; +1 up, -1 down), mean; the fraction of steps each touch
  part touches the object; and the fraction of steps in which the thumb opposes a finger:
  both touch the object, and the thumb's last link and that finger's last link are on
  opposite sides of the object's centre (their directions from it, seen across a cylinder's
  or capsule's axis, more than 90 degrees apart).
- **strategy** (:func:`strategy`), from the hold: ``flicked`` (the object left the table but
  ends out of the hand), ``lifted clear`` (held, the hand off the table in most scored steps),
  ``cradled on the table`` (held, the hand resting on the table in most scored steps),
  ``pinned`` (the object touches the hand and the table in most scored steps, not lifted),
  ``touched`` (some contact, none of those), ``none``.

The package, by concern: :mod:`.definitions` (the thresholds and names above),
:mod:`.geometry` (the scene and shapes a trial's metrics need), :mod:`.metrics` (the metrics
of one trace), :mod:`.strategy` (the strategy classes), :mod:`.record` (recording a genome's
trials), :mod:`.table` (the CSV), :mod:`.summary` (the held trials' ranges and medians) and
:mod:`.figure` (the figure).
"""

from __future__ import annotations

from prehension_rs.behaviour.definitions import (
    DECELERATED_BELOW,
    LIFT_LAG_S,
    LIFT_LEAD_S,
    LIFT_MIN_S,
    LIFTED_M,
    ONSET_FRACTION,
    TOUCH_PARTS,
)
from prehension_rs.behaviour.figure import plot_behaviour
from prehension_rs.behaviour.geometry import TrialGeometry, object_bottom, trial_geometry
from prehension_rs.behaviour.metrics import trial_behaviour
from prehension_rs.behaviour.record import record_behaviour
from prehension_rs.behaviour.strategy import STRATEGIES, strategy
from prehension_rs.behaviour.summary import SUMMARY_MEASURES, held_by_object, held_summary
from prehension_rs.behaviour.table import BEHAVIOUR_COLUMNS, write_behaviour_csv
from prehension_rs.trace import hand_speed

__all__ = [
    "BEHAVIOUR_COLUMNS",
    "DECELERATED_BELOW",
    "LIFTED_M",
    "LIFT_LAG_S",
    "LIFT_LEAD_S",
    "LIFT_MIN_S",
    "ONSET_FRACTION",
    "STRATEGIES",
    "SUMMARY_MEASURES",
    "TOUCH_PARTS",
    "TrialGeometry",
    "hand_speed",
    "held_by_object",
    "held_summary",
    "object_bottom",
    "plot_behaviour",
    "record_behaviour",
    "strategy",
    "trial_behaviour",
    "trial_geometry",
    "write_behaviour_csv",
]
