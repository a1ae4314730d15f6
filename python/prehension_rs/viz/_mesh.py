"""Triangle meshes shared by the 3-D views (:mod:`.geometry`), the glTF export (:mod:`.gltf`)
and the report's viewer: the balls, capsules, boxes, ellipsoids and cylinders the drawings
are made of, and the collider shapes as data (``model_info``'s shape dicts: a link's in its
body's frame, an object's as the simulation builds it) with the mesh of each. A pose's
rotation is :func:`prehension_rs.trace.rotation_matrices`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple, Optional

import numpy as np
import numpy.typing as npt

from prehension_rs.trace import rotation_matrices

__all__ = [
    "POINT_KEYS",
    "Mesh",
    "body_frame",
    "box",
    "capsule",
    "cylinder",
    "ellipsoid",
    "link_mesh",
    "merged",
    "object_mesh",
    "object_shapes",
    "posed",
    "shape_mesh",
    "sphere_rings",
    "turned",
]

F64 = npt.NDArray[np.float64]

#: Vertices around a ring and latitude bands of a sphere.
_AROUND, _LATITUDES = 16, 8
#: The keys of a shape dict that hold a point; the others hold sizes and angles.
POINT_KEYS = ("centre_m", "a_m", "b_m")


class Mesh(NamedTuple):
    """A triangle mesh: positions and unit normals (n, 3), counter-clockwise triangles (m, 3)."""

    positions: F64
    normals: F64
    triangles: npt.NDArray[np.int64]


def sphere_rings(radius: float, length: float) -> Mesh:
    """A capsule along +z from z = 0 to z = ``length`` (a sphere if 0): latitude rings of a
    lower and an upper hemisphere, their equators joined by a cylinder, and the two poles."""
    half = _LATITUDES // 2
    lat = (np.arange(1, _LATITUDES) / _LATITUDES - 0.5) * np.pi
    rings = [(a, 0.0) for i, a in enumerate(lat, 1) if i <= half]
    rings += [(a, length) for i, a in enumerate(lat, 1) if i > half or (i == half and length > 0)]
    lon = np.linspace(0, 2 * np.pi, _AROUND, endpoint=False)
    normals = [np.array([[0.0, 0.0, -1.0]])]
    centres = [np.zeros((1, 3))]
    for a, z in rings:
        ring = np.stack(
            [np.cos(a) * np.cos(lon), np.cos(a) * np.sin(lon), np.full(_AROUND, np.sin(a))], 1
        )
        normals.append(ring)
        centres.append(np.tile([0.0, 0.0, z], (_AROUND, 1)))
    normals.append(np.array([[0.0, 0.0, 1.0]]))
    centres.append(np.array([[0.0, 0.0, length]]))
    n = np.vstack(normals)
    j = np.arange(_AROUND)
    k = (j + 1) % _AROUND
    north = 1 + len(rings) * _AROUND
    tris = [np.stack([np.zeros(_AROUND, np.int64), 1 + k, 1 + j], 1)]
    for r in range(len(rings) - 1):
        a, b = 1 + r * _AROUND, 1 + (r + 1) * _AROUND
        tris += [np.stack([a + j, a + k, b + k], 1), np.stack([a + j, b + k, b + j], 1)]
    top = north - _AROUND
    tris.append(np.stack([np.full(_AROUND, north), top + j, top + k], 1))
    return Mesh(np.vstack(centres) + radius * n, n, np.vstack(tris).astype(np.int64))


def turned(mesh: Mesh, matrix: F64, offset: Optional[F64] = None) -> Mesh:
    """``mesh`` rotated by ``matrix`` and moved by ``offset``."""
    moved = mesh.positions @ matrix.T + (0.0 if offset is None else offset)
    return Mesh(moved, mesh.normals @ matrix.T, mesh.triangles)


def _along(axis: F64) -> F64:
    """A rotation taking +z onto the unit vector ``axis``."""
    helper = np.eye(3)[0] if abs(axis[0]) < 0.9 else np.eye(3)[1]
    e1 = np.cross(helper, axis)
    e1 /= np.linalg.norm(e1)
    return np.column_stack([e1, np.cross(axis, e1), axis])


def capsule(end: F64, radius: float) -> Mesh:
    """A capsule of ``radius`` from the origin to ``end`` (a ball if ``end`` is 0)."""
    length = float(np.linalg.norm(end))
    if length == 0:
        return sphere_rings(radius, 0.0)
    return turned(sphere_rings(radius, length), _along(end / length))


def box(centre: F64, half: F64) -> Mesh:
    """An axis-aligned box: four vertices per face so that each face has its own normal."""
    positions: list[F64] = []
    normals: list[F64] = []
    tris: list[list[int]] = []
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
    for k in range(3):
        for sign in (1.0, -1.0):
            n = sign * np.eye(3)[k]
            u, v = np.eye(3)[(k + 1) % 3], np.eye(3)[(k + 2) % 3]
            if sign < 0:
                u, v = v, u  # keep u x v = n: counter-clockwise seen from outside
            face = n + corners[:, :1] * u + corners[:, 1:] * v
            base = 4 * len(positions)
            positions.append(centre + half * face)
            normals.append(np.tile(n, (4, 1)))
            tris += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return Mesh(np.vstack(positions), np.vstack(normals), np.array(tris, dtype=np.int64))


def cylinder(radius: float, height: float) -> Mesh:
    """A closed cylinder along +z centred on the origin, with flat caps."""
    lon = np.linspace(0, 2 * np.pi, 2 * _AROUND, endpoint=False)
    m = len(lon)
    rim = np.stack([np.cos(lon), np.sin(lon), np.zeros(m)], 1)
    up = np.array([0.0, 0.0, 1.0])
    h = height / 2
    positions = [radius * rim - h * up, radius * rim + h * up]
    normals = [rim, rim]
    j = np.arange(m)
    k = (j + 1) % m
    tris = [np.stack([j, k, m + k], 1), np.stack([j, m + k, m + j], 1)]
    for sign in (-1.0, 1.0):
        base = sum(len(p) for p in positions)
        positions += [np.array([sign * h * up]), radius * rim + sign * h * up]
        normals += [np.tile(sign * up, (m + 1, 1))]
        a, b = (base + 1 + j, base + 1 + k) if sign > 0 else (base + 1 + k, base + 1 + j)
        tris.append(np.stack([np.full(m, base), a, b], 1))
    return Mesh(np.vstack(positions), np.vstack(normals), np.vstack(tris).astype(np.int64))


def ellipsoid(centre: F64, radii: F64) -> Mesh:
    """An axis-aligned ellipsoid: a unit sphere stretched by ``radii``, its normals the
    surface's (the sphere's divided by the radii, renormalised)."""
    unit = sphere_rings(1.0, 0.0)
    n = unit.normals / radii
    return Mesh(
        unit.positions * radii + centre,
        n / np.linalg.norm(n, axis=1, keepdims=True),
        unit.triangles,
    )


def merged(meshes: Sequence[Mesh]) -> Mesh:
    """One mesh of all of ``meshes`` (at least one), their triangles renumbered."""
    starts = np.cumsum([0, *(len(m.positions) for m in meshes[:-1])])
    return Mesh(
        np.vstack([m.positions for m in meshes]),
        np.vstack([m.normals for m in meshes]),
        np.vstack([m.triangles + start for m, start in zip(meshes, starts)]),
    )


def _turn_y(angle_rad: float) -> F64:
    """The rotation by ``angle_rad`` about +y, right-handed (a cuboid's ``rot_y_rad``)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def shape_mesh(shape: Mapping[str, Any]) -> Mesh:
    """The mesh of one shape dict, in the shape's frame: a ``ball`` (``centre_m``,
    ``radius_m``), a ``capsule`` or ``cylinder`` (``a_m``, ``b_m``, ``radius_m``), a ``cuboid``
    (``centre_m``, ``half_m``, optional ``rot_y_rad`` about +y) or an ``ellipsoid``
    (``centre_m``, ``radii_m``). ValueError for another kind."""
    kind = shape["kind"]
    point = {k: np.asarray(shape[k], dtype=np.float64) for k in POINT_KEYS if k in shape}
    if kind == "ball":
        return turned(capsule(np.zeros(3), float(shape["radius_m"])), np.eye(3), point["centre_m"])
    if kind == "capsule":
        a, b = point["a_m"], point["b_m"]
        return turned(capsule(b - a, float(shape["radius_m"])), np.eye(3), a)
    if kind == "cylinder":
        a, b = point["a_m"], point["b_m"]
        length = float(np.linalg.norm(b - a))
        body = cylinder(float(shape["radius_m"]), length)
        return turned(body, _along((b - a) / length), (a + b) / 2)
    if kind == "cuboid":
        half = np.asarray(shape["half_m"], dtype=np.float64)
        turn = _turn_y(float(shape.get("rot_y_rad", 0.0)))
        return turned(box(np.zeros(3), half), turn, point["centre_m"])
    if kind == "ellipsoid":
        return ellipsoid(point["centre_m"], np.asarray(shape["radii_m"], dtype=np.float64))
    allowed = "ball, capsule, cylinder, cuboid, ellipsoid"
    raise ValueError(f"unknown shape kind {kind!r}; allowed: {allowed}")


def body_frame(shape: Mapping[str, Any], anchor_m: Sequence[float]) -> dict[str, Any]:
    """A link's shape dict (``model_info``'s, in the zero-posture world frame) in the link's
    body frame: every link body has the identity orientation in the zero posture and its
    origin on its joint's anchor ``anchor_m``, so a shift by the anchor suffices."""
    out = dict(shape)
    for key in POINT_KEYS:
        if key in out:
            out[key] = [float(v) - float(o) for v, o in zip(out[key], anchor_m)]
    return out


def link_mesh(link: Mapping[str, Any]) -> Optional[Mesh]:
    """The mesh of a link (a ``model_info`` link: ``anchor_m`` and ``shapes``) in its body
    frame, all its collider shapes in one; ``None`` for a massless spacer, which has none."""
    shapes = [body_frame(s, link["anchor_m"]) for s in link["shapes"]]
    return merged([shape_mesh(s) for s in shapes]) if shapes else None


def object_shapes(shape: str, size_m: Sequence[float]) -> list[dict[str, Any]]:
    """An object (``shape`` and ``size_m`` of an object spec) as shape dicts in its body's
    frame, as the simulation builds it: cylinders and capsules along the body's y axis, as
    Rapier's (the cylinder's body starts turned 90 degrees about x, so that it stands on the
    table; the capsule lies along the world's y). ValueError for an unknown shape."""
    size = [float(v) for v in size_m]
    zero = [0.0, 0.0, 0.0]
    if shape == "sphere":
        return [{"kind": "ball", "centre_m": zero, "radius_m": size[0]}]
    if shape in ("cylinder", "capsule"):
        half = size[1] / 2 - (size[0] if shape == "capsule" else 0.0)
        ends = {"a_m": [0.0, -half, 0.0], "b_m": [0.0, half, 0.0]}
        return [{"kind": shape, **ends, "radius_m": size[0]}]
    if shape == "box":
        return [{"kind": "cuboid", "centre_m": zero, "half_m": [v / 2 for v in size]}]
    if shape == "ellipsoid":
        return [{"kind": "ellipsoid", "centre_m": zero, "radii_m": size}]
    raise ValueError(f"unknown object shape {shape!r}")


def object_mesh(shape: str, size_m: Sequence[float]) -> Mesh:
    """The mesh of :func:`object_shapes` in the object's body frame. ValueError for an
    unknown shape."""
    return merged([shape_mesh(s) for s in object_shapes(shape, size_m)])


def posed(mesh: Mesh, pose: F64) -> Mesh:
    """``mesh`` moved from its body's frame to ``pose`` (x y z qx qy qz qw)."""
    return turned(mesh, rotation_matrices(np.asarray(pose[3:], dtype=np.float64)), pose[:3])
