"""3-D geometry of a recorded trial: the skeleton of the arm and hand, the object's
surface, the views that frame them."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Optional

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import numpy as np
import numpy.typing as npt

from prehension_rs.viz._common import *  # noqa: F403
from prehension_rs.viz._common import _palm_name, link_parents, link_tree
from prehension_rs.viz._mesh import object_mesh, posed

# --- Figure 6: 3-D skeleton -------------------------------------------------------------------


#: Line widths (points) of the arm's and the hand's segments in ``skeleton``.
_ARM_WIDTH, _HAND_WIDTH = 7.0, 3.0
#: A link closer than this to its parent's origin shares it (a spacer between two DOFs).
_SAME_ORIGIN_M = 1e-6
#: A digit's tip, as a fraction of the segment before it.
_TIP_FRACTION = 0.8
#: The palm's corners: the knuckles of the fingers with these touch sensors (index, pinky).
_PALM_EDGE_SENSORS = (1, 4)


def skeleton(
    names: Sequence[str],
    poses: npt.NDArray[np.float64],
    links: Optional[Sequence[Mapping[str, Any]]] = None,
) -> tuple[list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float]], Any]:
    """Segments (start, end, width) of the arm and hand at one step, and the palm polygon.

    ``poses`` is (n_links, 7), the body frames of ``record["link_poses"]``; ``links`` the
    core's link tree (``model_info(...)["links"]``, default the paper's body). Each link is
    drawn from its parent's origin to its own (nothing for a spacer at its parent's origin),
    the arm's links up to the palm thick, a digit's last link with a short tip beyond it;
    the palm is the quadrilateral from the wrist to the index's and the pinky's knuckles.
    """
    tree = link_tree() if links is None else tuple(links)
    parents = link_parents(names, tree)
    sensor = {str(link["name"]): link.get("touch_sensor") for link in tree}
    # The palm: the link the index finger (touch sensor 1) hangs on; the arm ends there.
    first_index = next((i for i, n in enumerate(names) if sensor.get(n) == 1), None)
    found = None if first_index is None else parents[first_index]
    palm = len(names) - 1 if found is None else found
    p = poses[:, :3]

    def moved(i: int) -> Optional[int]:
        """The nearest ancestor of link ``i`` at another origin."""
        up = parents[i]
        while up is not None and np.linalg.norm(p[i] - p[up]) <= _SAME_ORIGIN_M:
            up = parents[up]
        return up

    has_child = {q for q in parents if q is not None}
    segs: list[tuple[Any, Any, float]] = []
    for i, parent in enumerate(parents):
        if parent is None or np.linalg.norm(p[i] - p[parent]) <= _SAME_ORIGIN_M:
            continue
        segs.append((p[parent], p[i], _ARM_WIDTH if i <= palm else _HAND_WIDTH))
    for i in range(palm + 1, len(names)):
        up = moved(i)
        if i not in has_child and up is not None:
            segs.append((p[i], p[i] + _TIP_FRACTION * (p[i] - p[up]), _HAND_WIDTH))
    edges = [
        next(
            (i for i in range(len(names)) if parents[i] == palm and sensor.get(names[i]) == s), None
        )
        for s in _PALM_EDGE_SENSORS
    ]
    palm_polygon = None
    if None not in edges:
        ik, pk = p[edges[0]], p[edges[1]]
        half = 0.5 * (ik - pk)
        palm_polygon = np.array([p[palm] + half, ik, pk, p[palm] - half])
    return segs, palm_polygon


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


def _object_surface(pose: npt.NDArray[np.float64], shape: str, size: Sequence[float]) -> Any:
    """The object's surface at ``pose`` (x y z qx qy qz qw) as polygons, from the mesh the
    glTF export draws too (``_mesh.object_mesh``): a box's six faces (6, 4, 3), any other
    shape's triangles (m, 3, 3)."""
    mesh = posed(object_mesh(shape, size), np.asarray(pose, dtype=np.float64))
    if shape == "box":  # four vertices per face, in order around it
        return mesh.positions.reshape(6, 4, 3)
    return mesh.positions[mesh.triangles]


#: An object is drawn, and framed, only while its centre is within this distance of the
#: table top's height or of the hand: one knocked off the table falls without end (there is
#: no floor), and framing it would shrink the robot to a speck.
NEAR_M = 0.15


def _hand_links(names: Sequence[str]) -> slice:
    """The links from the wrist onwards: the hand."""
    return slice(list(names).index("wrist_abduction") if "wrist_abduction" in names else 6, None)


def _palm_link(names: Sequence[str]) -> int:
    """Index in a record's links of the palm's link (the core's ``scene.palm_link``, whose
    origin ``behaviour`` takes as the hand's point); in a hand-made record without it, the
    first link of the hand; ValueError if the record has no such link."""
    palm, names = _palm_name(), list(names)
    if palm is not None and palm in names:
        return names.index(palm)
    first = int(_hand_links(names).start)
    if first >= len(names):
        raise ValueError(f"the record's {len(names)} links have no palm link ({palm!r})")
    return first


def _hand_distance(record: Mapping[str, Any]) -> npt.NDArray[np.float64]:
    """(T,) distance from the object's centre to the nearest hand link origin."""
    centre = np.asarray(record["object_pose"])[:, :3]
    hand = np.asarray(record["link_poses"])[:, _hand_links(record["link_names"]), :3]
    return np.asarray(np.linalg.norm(hand - centre[:, None, :], axis=-1).min(axis=1))


def object_near(
    record: Mapping[str, Any], table_top_z_m: float, within_m: float = NEAR_M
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
    record: Mapping[str, Any], near: npt.NDArray[np.bool_], *, short: bool = False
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
    local = object_mesh(obj["shape"], obj["size_m"]).positions
    radius = float(np.linalg.norm(local, axis=-1).max())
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
