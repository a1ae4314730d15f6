"""The metrics of one recorded trial (the package docs define each): the reach, the closing
window, the lift's rotation and the hold, numpy over the trace of ``Evaluator.record``."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np
import numpy.typing as npt

from prehension_rs.behaviour.definitions import (
    ARM_STILL,
    DECELERATED_BELOW,
    LIFT_JOINTS,
    LIFT_LAG_S,
    LIFT_LEAD_S,
    LIFT_MIN_S,
    LIFTED_M,
    MOST,
    ONSET_FRACTION,
    TOUCH_PARTS,
)
from prehension_rs.behaviour.geometry import F64, TrialGeometry, link_shape_bottom, object_bottom
from prehension_rs.behaviour.strategy import strategy
from prehension_rs.trace import hand_speed, rotation_matrices

__all__ = ["trial_behaviour"]

Bools = npt.NDArray[np.bool_]


def _first(mask: Bools, start: int = 0) -> Optional[int]:
    hits = np.flatnonzero(mask[start:])
    return int(hits[0]) + start if len(hits) else None


def _lift_onset(clearance: F64, start: int, min_steps: int) -> Optional[int]:
    """The first step from ``start`` at which the object leaves the table (its lowest point
    above :data:`LIFTED_M`) and stays off it for at least ``min_steps`` steps; None if it
    never does (a NaN clearance, a broken-down trace, counts as on the table)."""
    off = clearance > LIFTED_M
    n = len(off)
    i = start
    while (begin := _first(off, i)) is not None:
        back = _first(~off, begin)
        end = n if back is None else back
        if end - begin >= min_steps:
            return begin
        i = end
    return None


def _onset(mask: Bools) -> Optional[int]:
    """The first step from 1 on at which ``mask`` turns true."""
    if len(mask) < 2:
        return None
    hit = _first(mask[1:] & ~mask[:-1])
    return None if hit is None else hit + 1


def _nan_if_none(x: Optional[float]) -> float:
    return float("nan") if x is None else float(x)


@dataclass(frozen=True)
class _Trace:
    """The arrays of a recorded trial every phase reads."""

    #: (T,) the end of each control step, s; ``dt`` one control step, s.
    t: F64
    dt: float
    #: (T,) the hand's speed (:func:`hand_speed`), m/s.
    speed: F64
    #: (T, links, 7) link poses and (T, links) joint angles, rad.
    poses: F64
    q: F64
    #: (T,) the hand touches the table; (T, parts) each touch part touches the object, and
    #: (T,) any does.
    table_c: Bools
    obj_parts: Bools
    obj_c: Bools
    #: First scored step, clipped to the trial.
    sfrom: int

    @property
    def n(self) -> int:
        return len(self.t)


def _trace(record: Mapping[str, Any], geo: TrialGeometry) -> _Trace:
    t = np.asarray(record["time_s"], dtype=np.float64)
    n = len(t)
    obj_parts: Bools = np.asarray(record["object_contacts"]) > 0
    return _Trace(
        t=t,
        dt=float(t[1] - t[0]) if n > 1 else float(t[0]),
        speed=hand_speed(record, geo.palm_link),
        poses=np.asarray(record["link_poses"], dtype=np.float64),
        q=np.asarray(record["joint_angles"], dtype=np.float64),
        table_c=np.asarray(record["table_contacts"]).sum(axis=1) > 0,
        obj_parts=obj_parts,
        obj_c=np.asarray(obj_parts.any(axis=1), dtype=bool),
        sfrom=min(geo.score_from_step, n),
    )


def trial_behaviour(record: Mapping[str, Any], geo: TrialGeometry) -> dict[str, Any]:
    """Every metric of the module docs for one recorded trial, as a dict of
    :data:`BEHAVIOUR_COLUMNS` (less ``trial`` and ``object``); NaN where a metric does not
    apply (no contact, no lift). For plots, ``phases`` holds the step indices of the reach's
    end and of the lift onset (None if none), ``series`` the time (s), hand speed (m/s),
    object clearance above the table (m), palm normal's z, forearm twist (deg) and mean
    finger flexion of every step."""
    tr = _trace(record, geo)
    n = tr.n
    out: dict[str, Any] = {}
    outcome = record.get("outcome", {})
    out["fitness"] = float(outcome.get("fitness", np.nan))
    out["held"] = bool(outcome.get("held", False))
    grasp = np.asarray(record["grasp"])[tr.sfrom :].sum()
    out["grasp_steps"] = int(outcome.get("grasp_steps", grasp))

    reach, end_i = _reach(tr)
    out.update(reach)
    bottom = object_bottom(np.asarray(record["object_pose"], dtype=np.float64), geo.object)
    clearance = bottom - geo.table_top_z_m
    lift = _lift_onset(clearance, end_i + 1, round(LIFT_MIN_S / tr.dt))
    lead = round(LIFT_LEAD_S / tr.dt)
    flex = np.asarray(record["sensors"], dtype=np.float64)[:, _hand_proprio()].mean(axis=1)
    out.update(_closing(tr, geo, flex, end_i, lift, lead))
    out["object_moved_at_grasp_m"] = _moved_at_grasp(record)
    # The palm faces +y of its link.
    normal_z = rotation_matrices(tr.poses[:, geo.palm_link, 3:])[:, 2, 1]
    out["lift_onset_s"] = _nan_if_none(None if lift is None else tr.t[lift])
    out.update(_lift_rotation(tr, geo, normal_z, lift, lead))
    out.update(_peak_clearance(tr, clearance))
    out.update(_hold(record, tr, geo, bottom, clearance, normal_z))

    has_scored = tr.sfrom < n
    out["strategy"] = strategy(
        held=out["held"],
        object_touch_frac=float(tr.obj_c[tr.sfrom : n].mean()) if has_scored else 0.0,
        object_table_frac=out["hold_object_table_frac"],
        hand_table_frac=out["hold_table_touch_frac"],
        left_table=bool(out["peak_clearance_m"] > LIFTED_M),
        in_hand_at_end=bool(tr.obj_c[-1]) if n else False,
    )
    out["phases"] = (end_i, lift)
    out["series"] = {
        "time_s": tr.t,
        "speed_m_s": tr.speed,
        "clearance_m": clearance,
        "palm_normal_z": normal_z,
        "forearm_twist_deg": np.degrees(tr.q[:, geo.joints["forearm_twist"]]),
        "flexion": flex,
    }
    return out


def _reach(tr: _Trace) -> tuple[dict[str, Any], int]:
    """Phase 1: the reach's metrics and the step at which it ends. A contact already there
    after the first step (a posture that starts against the object) ends no reach: a contact
    counts where it begins."""
    t, speed, n = tr.t, tr.speed, tr.n
    first_obj, first_table = _onset(tr.obj_c), _onset(tr.table_c)
    contacts = [c for c in (first_obj, first_table) if c is not None]
    contact = min(contacts) if contacts else None
    window_end = contact if contact is not None else max(tr.sfrom - 1, 1)
    s = np.where(np.isfinite(speed), speed, -np.inf)
    peak_i = int(np.argmax(s[: window_end + 1])) if n > 1 else 0
    peak = float(speed[peak_i]) if n > 1 else float("nan")
    low = speed < ONSET_FRACTION * peak
    below_before = np.flatnonzero(low[1 : peak_i + 1]) + 1
    start_s = float(t[below_before[-1]]) if len(below_before) else 0.0
    stop_i = _first(low, peak_i + 1)
    ends = [i for i in (contact, stop_i) if i is not None]
    end_i = min(ends) if ends else n - 1
    out: dict[str, Any] = dict(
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
    return out, end_i


def _closing(
    tr: _Trace, geo: TrialGeometry, flex: F64, end_i: int, lift: Optional[int], lead: int
) -> dict[str, Any]:
    """Phase 2: the closing window, from the reach's end (step ``end_i``) to ``lead`` steps
    before the lift onset ``lift``, where the lift's rotation starts."""
    t, q, speed = tr.t, tr.q, tr.speed
    close_end = max(lift - lead, end_i + 1) if lift is not None else tr.n
    window = slice(end_i + 1, close_end)
    qd = np.abs(np.diff(q, axis=0, prepend=q[:1])) / tr.dt  # step 0: 0, its start unknown
    arm = qd[window][:, [geo.joints[j] for j in ARM_STILL]]
    twist = geo.joints["forearm_twist"]
    has = window.start < window.stop
    return dict(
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


def _moved_at_grasp(record: Mapping[str, Any]) -> float:
    """How far the object's centre is, horizontally, at the first grasp step (scored or not)
    from where it was after step 0 (m): what the hand pushed or swept it along the table
    before it grasped it; NaN if it never grasps it."""
    first = _first(np.asarray(record["grasp"], dtype=bool))
    if first is None:
        return float("nan")
    xy = np.asarray(record["object_pose"], dtype=np.float64)[:, :2]
    return float(np.linalg.norm(xy[first] - xy[0]))


def _lift_rotation(
    tr: _Trace, geo: TrialGeometry, normal_z: F64, lift: Optional[int], lead: int
) -> dict[str, float]:
    """Phase 3: the change of the lift's joints and of the palm normal's z from ``lead``
    steps before the lift onset to :data:`LIFT_LAG_S` after it (NaN without a lift)."""
    out: dict[str, float] = {}
    if lift is None:
        for j in LIFT_JOINTS:
            out[f"lift_{j}_deg"] = float("nan")
        out["lift_palm_normal_z_change"] = float("nan")
        return out
    a = max(lift - lead, 0)
    b = min(lift + round(LIFT_LAG_S / tr.dt), tr.n - 1)
    for j in LIFT_JOINTS:
        k = geo.joints[j]
        out[f"lift_{j}_deg"] = float(np.degrees(tr.q[b, k] - tr.q[a, k]))
    out["lift_palm_normal_z_change"] = float(normal_z[b] - normal_z[a])
    return out


def _peak_clearance(tr: _Trace, clearance: F64) -> dict[str, float]:
    """The object's highest clearance above the table over the trial and its time (the
    first step at it; NaN if no step has a clearance)."""
    if not np.any(np.isfinite(clearance)):
        return {"peak_clearance_m": float("nan"), "peak_clearance_s": float("nan")}
    i = int(np.nanargmax(clearance))
    return {"peak_clearance_m": float(clearance[i]), "peak_clearance_s": float(tr.t[i])}


def _hold(
    record: Mapping[str, Any],
    tr: _Trace,
    geo: TrialGeometry,
    bottom: F64,
    clearance: F64,
    normal_z: F64,
) -> dict[str, Any]:
    """The hold, over the scored steps: the hand on the table, the object's clearance above
    the table and the hand (``bottom``: the object's lowest point), the palm normal, the
    touch parts on the object and the thumb's opposition."""
    n = tr.n
    scored = slice(tr.sfrom, n)
    hand_bottom = (
        np.min([link_shape_bottom(shape, tr.poses[:, i]) for i, shape in geo.hand_shapes], axis=0)
        if geo.hand_shapes
        else np.full(n, np.nan)
    )
    has_scored = tr.sfrom < n
    touch = tr.obj_parts[scored].mean(axis=0) if has_scored else np.zeros(len(TOUCH_PARTS))
    out: dict[str, Any] = dict(
        hold_table_touch_frac=float(tr.table_c[scored].mean()) if has_scored else np.nan,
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
    opposed = _thumb_opposes(record, geo, tr.obj_parts)
    out["hold_thumb_opposition_frac"] = float(opposed[scored].mean()) if has_scored else np.nan
    return out


def _hand_proprio() -> slice:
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
