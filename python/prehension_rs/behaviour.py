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
- **lift onset**: the first step after the reach's end at which the object's lowest point is
  more than :data:`LIFTED_M` above the table top (none if never).
- **closing window** (phase 2): from the reach's end to :data:`LIFT_LEAD_S` before the lift
  onset, where the lift's rotation starts (to the end of the trial without a lift): touch
  on, fingers closing, the arm expected still. Over it: the hand's mean and maximum speed,
  the mean and maximum absolute joint speed of the arm's transport joints A-D (shoulder and
  elbow; the forearm and wrist may turn the hand onto the object: the forearm twist's change
  is its own column), and the mean finger flexion (hand proprioception, 0 open, 1 closed) at
  its start and end.
- **lift rotation** (phase 3): the change of the forearm twist (E), wrist flexion (F) and
  wrist abduction (G) angles, and of the palm normal's z, from :data:`LIFT_LEAD_S` before
  the lift onset to :data:`LIFT_LAG_S` after it (clipped to the trial).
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
"""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
import numpy.typing as npt

from prehension_rs._files import naming
from prehension_rs._native import Config, Evaluator, model_info
from prehension_rs.config import ConfigSource
from prehension_rs.viz._mesh import rotation_matrices

__all__ = [
    "BEHAVIOUR_COLUMNS",
    "DECELERATED_BELOW",
    "LIFTED_M",
    "LIFT_LAG_S",
    "LIFT_LEAD_S",
    "ONSET_FRACTION",
    "STRATEGIES",
    "TOUCH_PARTS",
    "TrialGeometry",
    "hand_speed",
    "object_bottom",
    "plot_behaviour",
    "record_behaviour",
    "strategy",
    "trial_behaviour",
    "trial_geometry",
    "write_behaviour_csv",
]

#: An arrival speed below this fraction of the peak is a decelerated reach (the paper's).
DECELERATED_BELOW = 0.3
#: The reach starts and ends where the hand's speed crosses this fraction of its peak.
ONSET_FRACTION = 0.05
#: The object is off the table once its lowest point is this far above the table top, m.
LIFTED_M = 0.005
#: The lift's rotation is measured from this long before the lift onset, s...
LIFT_LEAD_S = 0.3
#: ...to this long after it, s.
LIFT_LAG_S = 0.5
#: A hold measure counts as "most scored steps" from this fraction.
MOST = 0.5

#: The touch parts, the order of the trace's contact columns.
TOUCH_PARTS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "pinky", "palm")
#: The strategy classes of :func:`strategy`.
STRATEGIES: tuple[str, ...] = (
    "lifted clear",
    "cradled on the table",
    "pinned",
    "flicked",
    "touched",
    "none",
)
#: The arm's joints whose stillness phase 2 measures (A-D), and the lift's rotated joints.
_ARM_STILL = ("shoulder_abduction", "shoulder_flexion", "shoulder_rotation", "elbow_flexion")
_LIFT_JOINTS = ("forearm_twist", "wrist_flexion", "wrist_abduction")

#: Columns of ``behaviour_rKK.csv``: one row per trial (see the module docs for each).
BEHAVIOUR_COLUMNS: tuple[str, ...] = (
    "trial",
    "object",
    "fitness",
    "held",
    "grasp_steps",
    "peak_speed_m_s",
    "peak_time_s",
    "reach_start_s",
    "reach_end_s",
    "reach_duration_s",
    "first_contact",
    "object_contact_s",
    "object_arrival_frac",
    "object_step_frac",
    "table_contact_s",
    "table_arrival_frac",
    "table_step_frac",
    "decelerated",
    "closing_start_s",
    "closing_end_s",
    "closing_hand_speed_mean_m_s",
    "closing_hand_speed_max_m_s",
    "closing_arm_joint_speed_mean_deg_s",
    "closing_arm_joint_speed_max_deg_s",
    "closing_forearm_twist_deg",
    "closing_flexion_start",
    "closing_flexion_end",
    "lift_onset_s",
    "lift_forearm_twist_deg",
    "lift_wrist_flexion_deg",
    "lift_wrist_abduction_deg",
    "lift_palm_normal_z_change",
    "hold_table_touch_frac",
    "hold_object_table_frac",
    "hold_clearance_table_m",
    "hold_clearance_table_min_m",
    "hold_clearance_hand_m",
    "hold_palm_normal_z",
    *(f"hold_touch_{p}" for p in TOUCH_PARTS),
    "hold_digits",
    "hold_thumb_opposition_frac",
    "strategy",
)

F64 = npt.NDArray[np.float64]


@dataclass(frozen=True)
class TrialGeometry:
    """What the metrics need besides the trace: the scene, the link shapes and the protocol."""

    #: Height of the table top, m.
    table_top_z_m: float
    #: Index of the palm's link in the trace's links.
    palm_link: int
    #: Trace link index of each joint of ``_ARM_STILL`` and of ``_LIFT_JOINTS`` by name.
    joints: Mapping[str, int]
    #: The colliders of the touch parts' links: (link index, shape dict in the link's frame).
    hand_shapes: tuple[tuple[int, Mapping[str, Any]], ...]
    #: The last link of each digit (thumb, index, middle, ring, pinky) and a point on its
    #: collider in that link's frame, m.
    digit_tips: tuple[tuple[int, tuple[float, float, float]], ...]
    #: The trial's object: ``shape`` and ``size_m``.
    object: Mapping[str, Any]
    #: First scored step (``trials.score_from_step``).
    score_from_step: int


def trial_geometry(config: ConfigSource, trial: int) -> TrialGeometry:
    """The geometry of trial ``trial`` under the resolved ``config``, from the core's model
    (``model_info``): link tree with shapes, scene, the trial's object."""
    config = Config(config)
    info = model_info(config)
    doc = config.to_dict()
    links = info["links"]
    names = [str(link["name"]) for link in links]
    scene = info["scene"]
    palm = scene["palm_link"]
    palm_index = names.index(palm) if isinstance(palm, str) else int(palm)
    hand_shapes: list[tuple[int, Mapping[str, Any]]] = []
    tips: dict[int, tuple[int, tuple[float, float, float]]] = {}
    for i, link in enumerate(links):
        if link.get("touch_sensor") is None:
            continue
        anchor = np.asarray(link["anchor_m"], dtype=np.float64)
        local = [_to_link_frame(shape, anchor) for shape in link["shapes"]]
        hand_shapes += [(i, shape) for shape in local]
        sensor = int(link["touch_sensor"])
        if sensor < 5 and local:  # a digit: its last link with a shape is its tip
            x, y, z = (float(v) for v in _shape_centre(local[0]))
            tips[sensor] = (i, (x, y, z))
    return TrialGeometry(
        table_top_z_m=float(scene["table_top_z_m"]),
        palm_link=palm_index,
        joints={n: names.index(n) for n in (*_ARM_STILL, *_LIFT_JOINTS)},
        hand_shapes=tuple(hand_shapes),
        digit_tips=tuple(tips[k] for k in sorted(tips)),
        object=dict(scene["trial_objects"][trial]),
        score_from_step=int(doc["trials"]["score_from_step"]),
    )


def _to_link_frame(shape: Mapping[str, Any], anchor: F64) -> dict[str, Any]:
    """A shape of ``model_info`` (zero-posture world frame, where every link body has the
    identity orientation and its origin on its anchor) in its link's frame."""
    out = dict(shape)
    for key in ("centre_m", "a_m", "b_m"):
        if key in out:
            out[key] = np.asarray(out[key], dtype=np.float64) - anchor
    return out


def _shape_centre(shape: Mapping[str, Any]) -> F64:
    if shape["kind"] == "capsule":
        ends = np.asarray(shape["a_m"], dtype=np.float64) + np.asarray(shape["b_m"])
        return np.asarray(0.5 * ends, dtype=np.float64)
    return np.asarray(shape["centre_m"], dtype=np.float64)


def _link_shape_bottom(shape: Mapping[str, Any], pose: F64) -> F64:
    """(T,) the lowest z of a link collider (in its link's frame) at the link's poses (T, 7)."""
    rot = rotation_matrices(pose[:, 3:])
    row = rot[:, 2, :]  # z of each body axis
    kind = shape["kind"]
    if kind == "capsule":
        a = pose[:, 2] + row @ np.asarray(shape["a_m"])
        b = pose[:, 2] + row @ np.asarray(shape["b_m"])
        return np.asarray(np.minimum(a, b) - float(shape["radius_m"]))
    centre = pose[:, 2] + row @ np.asarray(shape["centre_m"])
    if kind == "ball":
        return np.asarray(centre - float(shape["radius_m"]))
    if kind == "cuboid":
        c, s = np.cos(float(shape["rot_y_rad"])), np.sin(float(shape["rot_y_rad"]))
        turn = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        return np.asarray(centre - np.abs(row @ turn) @ np.asarray(shape["half_m"]))
    if kind == "ellipsoid":
        radii = np.asarray(shape["radii_m"])
        return np.asarray(centre - np.sqrt(((row * radii) ** 2).sum(axis=1)))
    raise ValueError(f"unknown link shape {kind!r}")


def object_bottom(pose: F64, obj: Mapping[str, Any]) -> F64:
    """(T,) the lowest z of the object (``shape``, ``size_m``) at its poses (T, 7); cylinders
    and capsules lie along their body's y axis, as Rapier's."""
    row = rotation_matrices(pose[:, 3:])[:, 2, :]
    z = pose[:, 2]
    size = [float(v) for v in obj["size_m"]]
    shape = obj["shape"]
    if shape == "sphere":
        return np.asarray(z - size[0])
    if shape == "cylinder":
        az = np.abs(row[:, 1])
        return np.asarray(z - 0.5 * size[1] * az - size[0] * np.sqrt(np.maximum(1 - az**2, 0)))
    if shape == "capsule":
        return np.asarray(z - 0.5 * (size[1] - 2 * size[0]) * np.abs(row[:, 1]) - size[0])
    if shape == "box":
        return np.asarray(z - np.abs(row) @ (0.5 * np.asarray(size)))
    if shape == "ellipsoid":
        return np.asarray(z - np.sqrt(((row * np.asarray(size)) ** 2).sum(axis=1)))
    raise ValueError(f"unknown object shape {shape!r}")


def hand_speed(record: Mapping[str, Any], palm_link: int) -> F64:
    """(T,) the hand's speed (m/s) at the end of each step: the palm link origin's mean
    speed over the step; NaN at step 0 (its start is not recorded)."""
    t = np.asarray(record["time_s"], dtype=np.float64)
    p = np.asarray(record["link_poses"], dtype=np.float64)[:, palm_link, :3]
    speed = np.full(len(t), np.nan)
    if len(t) > 1:
        speed[1:] = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)
    return speed


def _first(mask: npt.NDArray[np.bool_], start: int = 0) -> Optional[int]:
    hits = np.flatnonzero(mask[start:])
    return int(hits[0]) + start if len(hits) else None


def _onset(mask: npt.NDArray[np.bool_]) -> Optional[int]:
    """The first step from 1 on at which ``mask`` turns true."""
    if len(mask) < 2:
        return None
    hit = _first(mask[1:] & ~mask[:-1])
    return None if hit is None else hit + 1


def _nan_if_none(x: Optional[float]) -> float:
    return float("nan") if x is None else float(x)


def trial_behaviour(record: Mapping[str, Any], geo: TrialGeometry) -> dict[str, Any]:
    """Every metric of the module docs for one recorded trial, as a dict of
    :data:`BEHAVIOUR_COLUMNS` (less ``trial`` and ``object``); NaN where a metric does not
    apply (no contact, no lift). For plots, ``phases`` holds the step indices of the reach's
    end and of the lift onset (None if none), ``series`` the time (s), hand speed (m/s),
    object clearance above the table (m), palm normal's z, forearm twist (deg) and mean
    finger flexion of every step."""
    t = np.asarray(record["time_s"], dtype=np.float64)
    n = len(t)
    dt = float(t[1] - t[0]) if n > 1 else float(t[0])
    poses = np.asarray(record["link_poses"], dtype=np.float64)
    q = np.asarray(record["joint_angles"], dtype=np.float64)
    table_c: npt.NDArray[np.bool_] = np.asarray(record["table_contacts"]).sum(axis=1) > 0
    obj_parts: npt.NDArray[np.bool_] = np.asarray(record["object_contacts"]) > 0
    obj_c = np.asarray(obj_parts.any(axis=1), dtype=bool)
    speed = hand_speed(record, geo.palm_link)
    sfrom = min(geo.score_from_step, n)
    out: dict[str, Any] = {}
    outcome = record.get("outcome", {})
    out["fitness"] = float(outcome.get("fitness", np.nan))
    out["held"] = bool(outcome.get("held", False))
    out["grasp_steps"] = int(outcome.get("grasp_steps", np.asarray(record["grasp"])[sfrom:].sum()))

    # Phase 1: the reach. A contact already there after the first step (a posture that
    # starts against the object) ends no reach: a contact counts where it begins.
    first_obj, first_table = _onset(obj_c), _onset(table_c)
    contacts = [c for c in (first_obj, first_table) if c is not None]
    contact = min(contacts) if contacts else None
    window_end = contact if contact is not None else max(sfrom - 1, 1)
    s = np.where(np.isfinite(speed), speed, -np.inf)
    peak_i = int(np.argmax(s[: window_end + 1])) if n > 1 else 0
    peak = float(speed[peak_i]) if n > 1 else float("nan")
    low = speed < ONSET_FRACTION * peak
    below_before = np.flatnonzero(low[1 : peak_i + 1]) + 1
    start_s = float(t[below_before[-1]]) if len(below_before) else 0.0
    stop_i = _first(low, peak_i + 1)
    ends = [i for i in (contact, stop_i) if i is not None]
    end_i = min(ends) if ends else n - 1
    out.update(
        peak_speed_m_s=peak,
        peak_time_s=float(t[peak_i]),
        reach_start_s=start_s,
        reach_end_s=float(t[end_i]),
        reach_duration_s=float(t[end_i]) - start_s,
        first_contact="none"
        if contact is None
        else (
            "object+table"
            if first_obj == first_table
            else "object"
            if contact == first_obj
            else "table"
        ),
    )
    for name, c in (("object", first_obj), ("table", first_table)):
        arrival = float(speed[c - 1]) if c is not None and c >= 2 else float("nan")
        at_step = float(speed[c]) if c is not None and c >= 1 else float("nan")
        out[f"{name}_contact_s"] = _nan_if_none(None if c is None else t[c])
        out[f"{name}_arrival_frac"] = arrival / peak
        out[f"{name}_step_frac"] = at_step / peak
    first_frac = out["object_arrival_frac"] if contact == first_obj else out["table_arrival_frac"]
    out["decelerated"] = bool(np.isfinite(first_frac) and first_frac < DECELERATED_BELOW)

    # Phase 2: the closing window, from the reach's end to the start of the lift's rotation.
    bottom = object_bottom(np.asarray(record["object_pose"], dtype=np.float64), geo.object)
    clearance = bottom - geo.table_top_z_m
    lift = _first(clearance > LIFTED_M, end_i + 1)
    lead = round(LIFT_LEAD_S / dt)
    close_end = max(lift - lead, end_i + 1) if lift is not None else n
    window = slice(end_i + 1, close_end)
    qd = np.abs(np.diff(q, axis=0, prepend=q[:1])) / dt  # step 0: 0, its start unknown
    arm = qd[window][:, [geo.joints[j] for j in _ARM_STILL]]
    twist = geo.joints["forearm_twist"]
    flex = np.asarray(record["sensors"], dtype=np.float64)[:, _hand_proprio(record)].mean(axis=1)
    has = window.start < window.stop
    out.update(
        closing_start_s=float(t[end_i]),
        closing_end_s=float(t[close_end - 1]),
        closing_hand_speed_mean_m_s=float(np.nanmean(speed[window])) if has else np.nan,
        closing_hand_speed_max_m_s=float(np.nanmax(speed[window])) if has else np.nan,
        closing_arm_joint_speed_mean_deg_s=float(np.degrees(arm.mean())) if has else np.nan,
        closing_arm_joint_speed_max_deg_s=float(np.degrees(arm.max())) if has else np.nan,
        closing_forearm_twist_deg=float(np.degrees(q[close_end - 1, twist] - q[end_i, twist])),
        closing_flexion_start=float(flex[end_i]),
        closing_flexion_end=float(flex[close_end - 1]),
    )

    # Phase 3: the lift's rotation around its onset.
    palm_rot = rotation_matrices(poses[:, geo.palm_link, 3:])
    normal_z = palm_rot[:, 2, 1]  # the palm faces +y of its link
    out["lift_onset_s"] = _nan_if_none(None if lift is None else t[lift])
    if lift is not None:
        a = max(lift - lead, 0)
        b = min(lift + round(LIFT_LAG_S / dt), n - 1)
        for j in _LIFT_JOINTS:
            k = geo.joints[j]
            out[f"lift_{j}_deg"] = float(np.degrees(q[b, k] - q[a, k]))
        out["lift_palm_normal_z_change"] = float(normal_z[b] - normal_z[a])
    else:
        for j in _LIFT_JOINTS:
            out[f"lift_{j}_deg"] = float("nan")
        out["lift_palm_normal_z_change"] = float("nan")

    # The hold, over the scored steps.
    scored = slice(sfrom, n)
    hand_bottom = (
        np.min([_link_shape_bottom(shape, poses[:, i]) for i, shape in geo.hand_shapes], axis=0)
        if geo.hand_shapes
        else np.full(n, np.nan)
    )
    touch = obj_parts[scored].mean(axis=0) if sfrom < n else np.zeros(len(TOUCH_PARTS))
    has_scored = sfrom < n
    out.update(
        hold_table_touch_frac=float(table_c[scored].mean()) if has_scored else np.nan,
        hold_object_table_frac=float(np.asarray(record["object_table"])[scored].mean())
        if has_scored
        else np.nan,
        hold_clearance_table_m=float(clearance[scored].mean()) if has_scored else np.nan,
        hold_clearance_table_min_m=float(clearance[scored].min()) if has_scored else np.nan,
        hold_clearance_hand_m=float((bottom - hand_bottom)[scored].mean())
        if has_scored
        else np.nan,
        hold_palm_normal_z=float(normal_z[scored].mean()) if has_scored else np.nan,
    )
    for part, frac in zip(TOUCH_PARTS, touch):
        out[f"hold_touch_{part}"] = float(frac)
    out["hold_digits"] = "+".join(p for p, f in zip(TOUCH_PARTS, touch) if f >= MOST) or "-"
    opposed = _thumb_opposes(record, geo, obj_parts)
    out["hold_thumb_opposition_frac"] = float(opposed[scored].mean()) if has_scored else np.nan
    out["strategy"] = strategy(
        held=out["held"],
        object_touch_frac=float(obj_c[scored].mean()) if has_scored else 0.0,
        object_table_frac=out["hold_object_table_frac"],
        hand_table_frac=out["hold_table_touch_frac"],
        left_table=bool(np.nanmax(clearance) > LIFTED_M) if n else False,
        in_hand_at_end=bool(obj_c[-1]) if n else False,
    )
    out["phases"] = (end_i, lift)
    out["series"] = {
        "time_s": t,
        "speed_m_s": speed,
        "clearance_m": clearance,
        "palm_normal_z": normal_z,
        "forearm_twist_deg": np.degrees(q[:, geo.joints["forearm_twist"]]),
        "flexion": flex,
    }
    return out


def _hand_proprio(record: Mapping[str, Any]) -> slice:
    from prehension_rs.viz._common import _sensor_group

    return _sensor_group("hand_proprio")


def _thumb_opposes(
    record: Mapping[str, Any], geo: TrialGeometry, parts: npt.NDArray[np.bool_]
) -> npt.NDArray[np.bool_]:
    """(T,) whether the thumb and a finger both touch the object on opposite sides of its
    centre (across the axis of a cylinder or capsule)."""
    n = len(parts)
    if len(geo.digit_tips) < 2:
        return np.zeros(n, dtype=bool)
    poses = np.asarray(record["link_poses"], dtype=np.float64)
    obj = np.asarray(record["object_pose"], dtype=np.float64)
    axis = None
    if geo.object["shape"] in ("cylinder", "capsule"):
        axis = rotation_matrices(obj[:, 3:])[:, :, 1]
    dirs = []
    for link, local in geo.digit_tips:
        rot = rotation_matrices(poses[:, link, 3:])
        point = poses[:, link, :3] + rot @ np.asarray(local)
        d = point - obj[:, :3]
        if axis is not None:
            d = d - (d * axis).sum(axis=1, keepdims=True) * axis
        dirs.append(d)
    thumb = dirs[0]
    opposed = np.zeros(n, dtype=bool)
    for k, d in enumerate(dirs[1:], start=1):
        opposite = (thumb * d).sum(axis=1) < 0
        opposed |= parts[:, 0] & parts[:, k] & opposite
    return opposed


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


def record_behaviour(
    config: ConfigSource,
    genome: npt.NDArray[Any],
    *,
    threads: Optional[int] = None,
) -> list[dict[str, Any]]:
    """:func:`trial_behaviour` of every trial of ``genome`` under the resolved ``config``
    (one ``Evaluator.record`` per trial), each with its ``trial`` and ``object`` name."""
    evaluator = Evaluator(config, threads)
    rows = []
    for trial in range(evaluator.n_trials):
        geo = trial_geometry(config, trial)
        row = {"trial": trial, "object": str(geo.object["name"])}
        row.update(trial_behaviour(evaluator.record(genome, trial), geo))
        rows.append(row)
    return rows


def write_behaviour_csv(
    path: Union[str, os.PathLike[str]], rows: Sequence[Mapping[str, Any]]
) -> None:
    """``rows`` (of :func:`record_behaviour`) as a CSV of :data:`BEHAVIOUR_COLUMNS`."""
    with naming(path), open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, BEHAVIOUR_COLUMNS, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(row[k]) for k in BEHAVIOUR_COLUMNS})


def _cell(value: Any) -> Any:
    if isinstance(value, float):
        return "" if np.isnan(value) else f"{value:.6g}"
    return value


# --- the figure -------------------------------------------------------------------------------

_PHASE_COLOURS = ("#fde0c5", "#d5e8d4", "#dae8fc")
_PHASE_NAMES = ("1 reach", "2 close", "3 lift + hold")


def plot_behaviour(
    rows: Sequence[Mapping[str, Any]],
    out: Union[str, os.PathLike[str]],
    stem: str,
    *,
    title: str,
    score_from_s: float,
    formats: Sequence[str] = ("png", "svg"),
) -> list[Any]:
    """The behaviour of every trial in one figure: the hand speed profiles overlaid with the
    three phases (full trial, log scale; and the reach, linear), and beside them the arrival
    speed at the first contact per trial, the forearm twist and palm normal, the object's
    clearance above the table, and which parts touch the object and the table over the
    scored steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from prehension_rs.viz._common import _save

    fig = plt.figure(figsize=(15.0, 8.6), dpi=130, layout="constrained")
    grid = fig.add_gridspec(2, 3, width_ratios=(1.35, 1.0, 1.0))
    ax_speed = fig.add_subplot(grid[0, 0])
    ax_reach = fig.add_subplot(grid[1, 0])
    ax_arrive = fig.add_subplot(grid[0, 1])
    ax_twist = fig.add_subplot(grid[0, 2])
    ax_clear = fig.add_subplot(grid[1, 1])
    ax_touch = fig.add_subplot(grid[1, 2])
    colours = {"sphere": "tab:blue", "cylinder": "tab:orange"}
    t_end = max(float(r["series"]["time_s"][-1]) for r in rows)
    ends = [float(r["reach_end_s"]) for r in rows]
    lifts = [float(r["lift_onset_s"]) for r in rows if np.isfinite(r["lift_onset_s"])]
    bounds = [0.0, float(np.median(ends)), float(np.median(lifts)) if lifts else t_end, t_end]
    for ax in (ax_speed, ax_twist, ax_clear):
        for k in range(3):
            ax.axvspan(bounds[k], bounds[k + 1], color=_PHASE_COLOURS[k], zorder=-2, lw=0)
    for r in rows:
        s = r["series"]
        c = colours.get(str(r["object"]), "tab:gray")
        t, v = s["time_s"], s["speed_m_s"]
        ax_speed.plot(t, np.maximum(v, 1e-4), color=c, lw=0.7, alpha=0.8)
        end_i, lift = r["phases"]
        ax_speed.plot(t[end_i], max(v[end_i - 1] if end_i >= 1 else v[end_i], 1e-4), "kv", ms=4)
        if lift is not None:
            ax_speed.plot(t[lift], max(v[lift], 1e-4), "k^", ms=4)
        reach = t <= 0.6
        ax_reach.plot(t[reach], v[reach], color=c, lw=0.9, alpha=0.85)
        ax_reach.plot(float(r["peak_time_s"]), float(r["peak_speed_m_s"]), "o", color=c, ms=3)
        if end_i >= 1:
            ax_reach.plot(t[end_i - 1], v[end_i - 1], "kv", ms=4)
        ax_twist.plot(t, s["forearm_twist_deg"], color=c, lw=0.7, alpha=0.8)
        ax_clear.plot(t, 100 * s["clearance_m"], color=c, lw=0.7, alpha=0.8)
    ax_speed.set_yscale("log")
    ax_speed.set_ylim(1e-3, None)
    ax_speed.set_xlim(0, t_end)
    ax_speed.set_ylabel("hand (wrist centre) speed, m/s")
    ax_speed.set_xlabel("time (s)")
    ax_speed.axvline(score_from_s, color="0.3", lw=0.8, ls=":")
    ax_speed.set_title("hand speed, all trials; shading: median phases", fontsize=10)
    ax_speed.legend(
        [Patch(color=col) for col in _PHASE_COLOURS]
        + [Line2D([], [], color=col) for col in colours.values()]
        + [
            Line2D([], [], ls="", marker="v", color="k"),
            Line2D([], [], ls="", marker="^", color="k"),
        ],
        [*_PHASE_NAMES, *colours, "first contact (arrival)", "lift onset"],
        fontsize=7,
        loc="lower left",
        ncol=2,
    )
    ax_reach.set_xlim(0, 0.6)
    ax_reach.set_ylim(bottom=0)
    ax_reach.set_xlabel("time (s)")
    ax_reach.set_ylabel("hand speed, m/s")
    ax_reach.set_title(
        "phase 1: the reach (dot: peak, triangle: arrival at first contact)", fontsize=10
    )

    trials = np.array([int(r["trial"]) for r in rows])
    fracs = np.array(
        [
            float(r["object_arrival_frac"])
            if r["first_contact"].startswith("object")
            else float(r["table_arrival_frac"])
            for r in rows
        ]
    )
    bar_colours = [colours.get(str(r["object"]), "tab:gray") for r in rows]
    ax_arrive.bar(trials, np.nan_to_num(fracs), color=bar_colours)
    for x, r, f in zip(trials, rows, fracs):
        ax_arrive.text(
            x, np.nan_to_num(f) + 0.02, str(r["first_contact"])[:1], ha="center", fontsize=7
        )
    ax_arrive.axhline(DECELERATED_BELOW, color="k", lw=1.0, ls="--")
    ax_arrive.text(
        trials.max() + 0.4,
        DECELERATED_BELOW,
        " decelerated below",
        va="bottom",
        ha="right",
        fontsize=7,
    )
    ax_arrive.set_ylim(0, 1.15)
    ax_arrive.set_xticks(trials)
    ax_arrive.tick_params(axis="x", labelsize=7)
    ax_arrive.set_xlabel("trial (letter: first contact with t = table, o = object)")
    ax_arrive.set_ylabel("arrival speed / peak speed")
    ax_arrive.set_title("speed when the hand arrives at its first contact", fontsize=10)

    ax_twist.set_xlim(0, t_end)
    ax_twist.set_xlabel("time (s)")
    ax_twist.set_ylabel("forearm twist E (deg)")
    normal = np.array([float(r["hold_palm_normal_z"]) for r in rows])
    ax_twist.set_title(
        f"forearm twist; palm normal z in the hold {np.nanmin(normal):.2f}"
        f" to {np.nanmax(normal):.2f} (+1: up)",
        fontsize=10,
    )
    ax_clear.axhline(0, color="0.2", lw=0.8)
    ax_clear.set_xlim(0, t_end)
    ax_clear.set_xlabel("time (s)")
    ax_clear.set_ylabel("object bottom above table (cm)")
    table_frac = np.array([float(r["hold_table_touch_frac"]) for r in rows])
    ax_clear.set_title(
        f"the object's clearance; hand on the table in {100 * np.nanmean(table_frac):.0f}% "
        "of scored steps",
        fontsize=10,
    )
    touch = np.array(
        [
            [float(r[f"hold_touch_{p}"]) for p in TOUCH_PARTS]
            + [float(r["hold_thumb_opposition_frac"]), float(r["hold_table_touch_frac"])]
            for r in rows
        ]
    )
    image = ax_touch.imshow(touch.T, aspect="auto", cmap="Greens", vmin=0, vmax=1)
    ax_touch.set_yticks(
        range(len(TOUCH_PARTS) + 2),
        [*(f"{p} on object" for p in TOUCH_PARTS), "thumb opposes", "hand on table"],
        fontsize=7,
    )
    ax_touch.set_xticks(range(len(rows)), [str(t) for t in trials], fontsize=7)
    strategies = sorted({str(r["strategy"]) for r in rows})
    ax_touch.set_xlabel(
        "trial; strategy: "
        + ", ".join(f"{s} ({sum(r['strategy'] == s for r in rows)})" for s in strategies),
        fontsize=8,
    )
    ax_touch.set_title("the hold: fraction of scored steps", fontsize=10)
    fig.colorbar(image, ax=ax_touch, shrink=0.8)
    fig.suptitle(title, fontsize=11)
    return _save(fig, Path(out), stem, formats)
