"""Triangle meshes and rotations shared by the 3-D views (:mod:`.geometry`) and the glTF
export (:mod:`.gltf`): unit quaternions (x y z w) as rotation matrices, the capsules, boxes and
cylinders the drawings are made of, and each object shape as the simulation builds it."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple, Optional

import numpy as np
import numpy.typing as npt

__all__ = [
    "Mesh",
    "box",
    "capsule",
    "cylinder",
    "object_mesh",
    "posed",
    "rotation_matrices",
    "sphere_rings",
    "turned",
]

F64 = npt.NDArray[np.float64]

#: Vertices around a ring and latitude bands of a sphere.
_AROUND, _LATITUDES = 16, 8


class Mesh(NamedTuple):
    """A triangle mesh: positions and unit normals (n, 3), counter-clockwise triangles (m, 3)."""

    positions: F64
    normals: F64
    triangles: npt.NDArray[np.int64]


def rotation_matrices(q: F64) -> F64:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4) x y z w."""
    x, y, z, w = np.moveaxis(q / np.linalg.norm(q, axis=-1, keepdims=True), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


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


def capsule(end: F64, radius: float) -> Mesh:
    """A capsule of ``radius`` from the origin to ``end`` (a ball if ``end`` is 0)."""
    length = float(np.linalg.norm(end))
    if length == 0:
        return sphere_rings(radius, 0.0)
    axis = end / length
    helper = np.eye(3)[0] if abs(axis[0]) < 0.9 else np.eye(3)[1]
    e1 = np.cross(helper, axis)
    e1 /= np.linalg.norm(e1)
    frame = np.column_stack([e1, np.cross(axis, e1), axis])
    return turned(sphere_rings(radius, length), frame)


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


#: Rapier's cylinders and capsules lie along their body's y axis: +z -> +y.
_Z_TO_Y = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def object_mesh(shape: str, size_m: Sequence[float]) -> Mesh:
    """An object (``shape`` and ``size_m`` of an object spec) in its body's frame, as the
    simulation builds it: cylinders and capsules along the body's y axis, as Rapier's (the
    cylinder's body starts turned 90 degrees about x, so that it stands on the table; the
    capsule lies along the world's y). ValueError for an unknown shape."""
    size = [float(v) for v in size_m]
    if shape == "sphere":
        return capsule(np.zeros(3), size[0])
    if shape == "cylinder":
        return turned(cylinder(size[0], size[1]), _Z_TO_Y)
    if shape == "box":
        return box(np.zeros(3), np.asarray(size) / 2)
    if shape == "capsule":
        straight = size[1] - 2 * size[0]
        return turned(sphere_rings(size[0], straight), _Z_TO_Y, np.array([0.0, -straight / 2, 0.0]))
    if shape == "ellipsoid":
        unit = sphere_rings(1.0, 0.0)
        radii = np.asarray(size)
        n = unit.normals / radii
        return Mesh(
            unit.positions * radii, n / np.linalg.norm(n, axis=1, keepdims=True), unit.triangles
        )
    raise ValueError(f"unknown object shape {shape!r}")


def posed(mesh: Mesh, pose: F64) -> Mesh:
    """``mesh`` moved from its body's frame to ``pose`` (x y z qx qy qz qw)."""
    return turned(mesh, rotation_matrices(np.asarray(pose[3:], dtype=np.float64)), pose[:3])
