"""3-D geometry of a recorded trial: the skeleton of the arm and hand, the object's
surface, the views that frame them."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Optional

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import numpy as np
import numpy.typing as npt

from prehension_rs.viz._common import *  # noqa: F403

# --- Figure 6: 3-D skeleton -------------------------------------------------------------------


def _rotate(q: npt.NDArray[np.float64], v: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Rotate v by the unit quaternion q = (x, y, z, w)."""
    u, w = q[:3], q[3]
    return np.asarray(
        2.0 * np.dot(u, v) * u + (w * w - np.dot(u, u)) * v + 2.0 * w * np.cross(u, v)
    )


#: Line widths (points) of the arm's and the hand's segments in ``skeleton``.
_ARM_WIDTH, _HAND_WIDTH = 7.0, 3.0


def skeleton(
    names: Sequence[str], poses: npt.NDArray[np.float64]
) -> tuple[list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float]], Any]:
    """Segments (start, end, width) of the arm and hand at one step, and the palm polygon.

    ``poses`` is (n_links, 7), the body frames of ``record["link_poses"]``; each link is drawn
    from its parent's origin to its own, a fingertip as a short extension of the last one.
    """
    idx = {n: i for i, n in enumerate(names)}
    p = poses[:, :3]
    segs: list[tuple[Any, Any, float]] = []
    arm = list(range(min(7, len(names))))  # the arm DOFs A..G come first
    for a, b in zip(arm, arm[1:]):
        if np.linalg.norm(p[b] - p[a]) > 1e-6:
            segs.append((p[a], p[b], _ARM_WIDTH))
    wrist = p[idx["wrist_abduction"]] if "wrist_abduction" in idx else p[arm[-1]]
    chains = [
        [f"{f}_{j}" for j in ("mp_abduction", "mp_flexion", "pip_flexion", "dip_flexion")]
        for f in ("index", "middle", "ring", "pinky")
    ]
    chains.append(
        ["thumb_mpa_abduction", "thumb_mpa_supination", "thumb_mpb_flexion", "thumb_pip_flexion"]
    )
    for chain in chains:
        pts = [wrist] if chain[0].startswith("thumb") else []
        for name in chain:
            if name in idx and (not pts or np.linalg.norm(p[idx[name]] - pts[-1]) > 1e-6):
                pts.append(p[idx[name]])
        if len(pts) >= 2:
            pts.append(pts[-1] + 0.8 * (pts[-1] - pts[-2]))
        for a, b in zip(pts, pts[1:]):
            segs.append((a, b, _HAND_WIDTH))
    palm = None
    knuckles = [f"{f}_mp_abduction" for f in ("index", "pinky")]
    if all(k in idx for k in knuckles):
        ik, pk = p[idx[knuckles[0]]], p[idx[knuckles[1]]]
        half = 0.5 * (ik - pk)
        palm = np.array([wrist + half, ik, pk, wrist - half])
    return segs, palm


def _clip(a: Any, b: Any, lo: Any, hi: Any) -> Optional[tuple[Any, Any]]:
    """The part of segment a-b inside the box [lo, hi] (Liang-Barsky), or None."""
    d = b - a
    t0, t1 = 0.0, 1.0
    for k in range(3):
        if abs(d[k]) < 1e-15:
            if not lo[k] <= a[k] <= hi[k]:
                return None
            continue
        ta, tb = sorted(((lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]))
        t0, t1 = max(t0, ta), min(t1, tb)
        if t0 > t1:
            return None
    return a + t0 * d, a + t1 * d


def _revolved(profile: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """A surface of revolution about the local y axis: ``profile`` is (n, 2) of (distance
    from the axis, position along it); returns the (n, around, 3) grid."""
    u = np.linspace(0, 2 * np.pi, 25)
    rho, along = profile[:, :1], profile[:, 1:]
    return np.stack(
        [rho * np.cos(u), np.broadcast_to(along, (len(profile), len(u))), rho * np.sin(u)],
        axis=-1,
    )


def _arc(radius: float, centre: float, a0: float, a1: float, n: int) -> npt.NDArray[np.float64]:
    a = np.linspace(a0, a1, n)
    return np.stack([radius * np.cos(a), centre + radius * np.sin(a)], axis=-1)


def _object_local(shape: str, size: Sequence[float]) -> Any:
    """The object's surface in its body's frame, as the simulation builds it: a (n, m, 3)
    grid, or for a box a (6, 4, 3) array of faces. Cylinders and capsules lie along the
    body's y axis, as Rapier's do (the cylinder's body starts turned 90 degrees about x, so
    that it stands on the table; the capsule lies along the world's y)."""
    if shape == "cylinder":
        r, h = size[0], size[1]
        rim = np.linspace(0.0, r, 4)
        side = np.linspace(-h / 2, h / 2, 6)
        profile = np.concatenate(
            [
                np.stack([rim, np.full_like(rim, -h / 2)], axis=-1),
                np.stack([np.full_like(side, r), side], axis=-1),
                np.stack([rim[::-1], np.full_like(rim, h / 2)], axis=-1),
            ]
        )
        return _revolved(profile)
    if shape == "capsule":
        r, half = size[0], size[1] / 2 - size[0]
        profile = np.concatenate(
            [_arc(r, -half, -np.pi / 2, 0.0, 7), _arc(r, half, 0.0, np.pi / 2, 7)]
        )
        return _revolved(profile)
    if shape == "box":
        hx, hy, hz = (0.5 * float(v) for v in size[:3])
        c = np.array(
            [[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
        )
        faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
        return c[np.array(faces)]
    unit = _revolved(_arc(1.0, 0.0, -np.pi / 2, np.pi / 2, 13))
    radii = np.array(size[:3] if shape == "ellipsoid" else [size[0]] * 3, dtype=float)
    return unit * radii


def _object_surface(pose: npt.NDArray[np.float64], shape: str, size: Sequence[float]) -> Any:
    """The object's surface (see _object_local) moved to ``pose`` (x y z qx qy qz qw)."""
    local = _object_local(shape, size)
    flat = local.reshape(-1, 3)
    world = np.array([_rotate(pose[3:], v) for v in flat]) + pose[:3]
    return world.reshape(local.shape)


#: An object is drawn, and framed, only while its centre is within this distance of the
#: table top's height or of the hand: one knocked off the table falls without end (there is
#: no floor), and framing it would shrink the robot to a speck.
NEAR_M = 0.15


def _hand_links(names: Sequence[str]) -> slice:
    """The links from the wrist onwards: the hand."""
    return slice(list(names).index("wrist_abduction") if "wrist_abduction" in names else 6, None)


def _hand_distance(record: dict[str, Any]) -> npt.NDArray[np.float64]:
    """(T,) distance from the object's centre to the nearest hand link origin."""
    centre = np.asarray(record["object_pose"])[:, :3]
    hand = np.asarray(record["link_poses"])[:, _hand_links(record["link_names"]), :3]
    return np.asarray(np.linalg.norm(hand - centre[:, None, :], axis=-1).min(axis=1))


def object_near(
    record: dict[str, Any], table_top_z_m: float, within_m: float = NEAR_M
) -> npt.NDArray[np.bool_]:
    """(T,) whether the object's centre is within ``within_m`` of the table top's height or
    of a hand link, step by step: the steps at which replays draw the object (the first
    other step is when it "left the table")."""
    centre = np.asarray(record["object_pose"])[:, :3]
    with np.errstate(invalid="ignore"):
        near = (np.abs(centre[:, 2] - table_top_z_m) <= within_m) | (
            _hand_distance(record) <= within_m
        )
    return np.asarray(near & np.isfinite(centre).all(axis=1))


def _object_note(
    record: dict[str, Any], near: npt.NDArray[np.bool_], *, short: bool = False
) -> Optional[str]:
    """A line saying when the object left the table and hand (``object_near``), or None if
    it never did; ``short`` leaves out that it is drawn only while near."""
    away = np.flatnonzero(~near)
    if not len(away):
        return None
    t = np.asarray(record["time_s"])
    z_end = float(np.asarray(record["object_pose"])[-1, 2])
    where = f"z = {z_end:.2f} m at the end" if np.isfinite(z_end) else "non-finite at the end"
    note = f"object left the table at t = {t[away[0]]:.2f} s ({where})"
    if short:
        return note + "; its curves run off the scale"
    return note + f"; drawn only within {100 * NEAR_M:.0f} cm of the table top or hand"


def _skeleton_points(
    names: Sequence[str], poses: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(N, 3) every segment end and palm corner that ``skeleton`` draws over the steps of
    ``poses`` (T, n_links, 7): of the arm and hand, and of the hand only."""
    arm: list[Any] = []
    hand: list[Any] = []
    for step in poses:
        segs, palm = skeleton(names, step)
        for a, b, w in segs:
            (arm if w >= _ARM_WIDTH else hand).extend((a, b))
        if palm is not None:
            hand.extend(palm)
    hand_pts = np.asarray(hand, dtype=float).reshape(-1, 3)
    return np.concatenate([np.asarray(arm, dtype=float).reshape(-1, 3), hand_pts]), hand_pts


def _object_points(
    obj_poses: npt.NDArray[np.float64], near: npt.NDArray[np.bool_], obj: dict[str, Any]
) -> npt.NDArray[np.float64]:
    """The corners of a box around the object at every step that it is drawn."""
    radius = float(np.linalg.norm(_object_local(obj["shape"], obj["size_m"]), axis=-1).max())
    centres = obj_poses[near, :3]
    return np.concatenate([centres - radius, centres + radius]).reshape(-1, 3)


def _limits(
    points: npt.NDArray[np.float64], margin: float, min_span: float
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The box around the finite ``points``, ``margin`` wider on each side and at least
    ``min_span`` along each axis."""
    points = points[np.isfinite(points).all(axis=1)]
    if not len(points):  # a diverged trial: any box, the drawing is cut to it
        points = np.zeros((1, 3))
    lo, hi = points.min(axis=0) - margin, points.max(axis=0) + margin
    grow = 0.5 * np.maximum(min_span - (hi - lo), 0.0)
    return lo - grow, hi + grow
