"""An animated glTF 2.0 binary (``.glb``) of one recorded trial, for Blender, three.js or any
glTF viewer: the 27 links of the arm and hand, the object and the table.

The simulation is Z-up (x forward, y to the robot's left, z up, metres) and glTF is Y-up: every
node hangs, flat, under one root node that turns the simulation frame by -90 degrees about x.
The animation therefore holds the record's world poses unchanged (float32 translations in
metres, unit quaternions x y z w), one keyframe per control step at ``time_s``.

A record carries each link's pose but not its collider shapes, so each link is drawn from the
poses alone, in its own frame at the first step: a capsule from its origin to its child's, a
ball where the child shares the origin (the spacers between the DOFs of one joint), a box
around the palm's children, and a short tip on a digit's last link. The object and the table
have their real shapes and sizes (the config's ``[scene]``). Nothing here simulates anything.
"""

from __future__ import annotations

import json
import os
import struct
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple, Optional, Union

import numpy as np
import numpy.typing as npt

from prehension_rs import _toml
from prehension_rs._files import make_dir, naming
from prehension_rs._native import __version__, model_info
from prehension_rs.analysis import trial_object
from prehension_rs.config import ConfigSource, resolved_dict
from prehension_rs.errors import GltfError

__all__ = ["OBJECT_NODE", "ROOT_NODE", "TABLE_NODE", "read_glb", "write_glb"]

PathLike = Union[str, "os.PathLike[str]"]
F64 = npt.NDArray[np.float64]

#: Name of the root node that turns the simulation's Z-up frame into glTF's Y-up.
ROOT_NODE = "simulation_z_up"
#: Name of the object's node (animated like the links).
OBJECT_NODE = "object"
#: Name of the table's node (static).
TABLE_NODE = "table"

_MAGIC = b"glTF"
_JSON_CHUNK = 0x4E4F534A
_BIN_CHUNK = 0x004E4942
_FLOAT, _UINT16, _UINT32 = 5126, 5123, 5125
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963
_TYPES = {1: "SCALAR", 3: "VEC3", 4: "VEC4"}
#: -90 degrees about x (x y z w): the simulation's +z becomes glTF's +y.
_Z_UP_TO_Y_UP = [-float(np.sqrt(0.5)), 0.0, 0.0, float(np.sqrt(0.5))]

#: Radius of the phalanges (the paper's sections are 7 to 9 mm).
_DIGIT_RADIUS_M = 0.004
#: A child closer than this to its parent's origin shares it (a spacer link).
_SAME_ORIGIN_M = 1e-3
#: A digit's tip, as a fraction of the segment before it.
_TIP_FRACTION = 0.75
_AROUND, _LATITUDES = 16, 8

#: Base colours, sRGB.
_COLOURS = {
    "arm": (0.30, 0.45, 0.69),
    "hand": (0.90, 0.90, 0.88),
    "object": (1.00, 0.50, 0.05),
    "table": (0.87, 0.72, 0.53),
}


class _Mesh(NamedTuple):
    """A triangle mesh: positions and unit normals (n, 3), counter-clockwise triangles (m, 3)."""

    positions: F64
    normals: F64
    triangles: npt.NDArray[np.int64]


# --- writing --------------------------------------------------------------------------------


def write_glb(
    record: Mapping[str, Any],
    path: PathLike,
    *,
    object_kind: Optional[str] = None,
    config: Optional[ConfigSource] = None,
) -> Path:
    """Write ``record`` (from ``Evaluator.record``) as an animated glTF binary at ``path``.

    ``object_kind`` is the trial's object, ``"sphere"`` (also for ``None``) or ``"cylinder"``;
    a ``scene.test_object`` in the config replaces it, as it does in the simulation.
    ``config`` is the run's config (TOML text or dict) for the object's, the table's and the
    arm's sizes; ``None`` means the paper's defaults. Returns ``path``. GltfError if the
    record is inconsistent (lengths, non-finite values, times not increasing) or the object
    kind unknown; ConfigError if ``config`` is not TOML.
    """
    names, time_s, poses, object_pose = _checked(record)
    doc = resolved_dict(config)
    scene = doc["scene"]
    gltf = _Builder()
    materials = {key: gltf.material(key, rgb) for key, rgb in _COLOURS.items()}

    # The link tree, the palm and the table's thickness as the core builds them.
    info = model_info(_toml.dumps(doc))
    palm_name = info["scene"]["palm_link"]
    palm = names.index(palm_name) if palm_name in names else len(names) - 1
    meshes = _link_meshes(names, poses[0], doc["body"], palm, _parents(names, info["links"]))
    nodes: list[int] = []
    for i, (name, mesh) in enumerate(zip(names, meshes)):
        part = "hand" if i >= palm else "arm"
        nodes.append(gltf.node(name, gltf.mesh(name, mesh, materials[part]), poses[0, i]))
    obj_mesh = _object_mesh(object_kind, scene)
    nodes.append(
        gltf.node(
            OBJECT_NODE, gltf.mesh(OBJECT_NODE, obj_mesh, materials["object"]), object_pose[0]
        )
    )
    table_mesh, table_pose = _table(scene, float(info["scene"]["table_half_thickness_m"]))
    table = gltf.node(TABLE_NODE, gltf.mesh(TABLE_NODE, table_mesh, materials["table"]), table_pose)
    root = gltf.root([*nodes, table])

    tracks = np.concatenate([poses, object_pose[:, None, :]], axis=1)
    gltf.animation("trial", time_s, nodes, tracks)
    return gltf.save(Path(path), root)


def _checked(record: Mapping[str, Any]) -> tuple[list[str], F64, F64, F64]:
    """The record's link names, times (T,), link poses (T, L, 7) and object poses (T, 7)."""
    missing = [k for k in ("link_names", "time_s", "link_poses", "object_pose") if k not in record]
    if missing:
        raise GltfError(f"the record has no {', '.join(missing)}: it is not a trial record")
    try:
        names = [str(n) for n in record["link_names"]]
        time_s = np.asarray(record["time_s"], dtype=np.float64)
        poses = np.asarray(record["link_poses"], dtype=np.float64)
        object_pose = np.asarray(record["object_pose"], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise GltfError(f"the record's names or arrays are unusable: {exc}") from None
    steps = len(time_s)
    if time_s.ndim != 1 or steps == 0:
        raise GltfError(f"time_s must be a non-empty 1-D array, got shape {time_s.shape}")
    if poses.shape != (steps, len(names), 7) or not names:
        raise GltfError(
            f"link_poses has shape {poses.shape}; expected ({steps}, {len(names)}, 7) for "
            f"{steps} steps and {len(names)} link names"
        )
    if object_pose.shape != (steps, 7):
        raise GltfError(f"object_pose has shape {object_pose.shape}; expected ({steps}, 7)")
    if not (np.isfinite(time_s).all() and np.isfinite(poses).all()):
        raise GltfError("the record holds non-finite times or link poses (a diverged trial?)")
    if not np.isfinite(object_pose).all():
        raise GltfError("the record holds non-finite object poses (a diverged trial?)")
    if time_s[0] < 0 or np.any(np.diff(time_s) <= 0):
        raise GltfError("time_s must be non-negative and strictly increasing")
    quats = np.concatenate([poses[..., 3:], object_pose[:, None, 3:]], axis=1)
    if np.any(np.linalg.norm(quats, axis=-1) < 0.5):
        raise GltfError("the record holds a rotation that is not a unit quaternion")
    return names, time_s, poses, object_pose


class _Builder:
    """The JSON document and the binary buffer of a glTF asset, filled in order."""

    def __init__(self) -> None:
        self.doc: dict[str, Any] = {
            "asset": {"version": "2.0", "generator": f"prehension-rs {__version__}"},
            "buffers": [],
            "bufferViews": [],
            "accessors": [],
            "materials": [],
            "meshes": [],
            "nodes": [],
        }
        self.bin = bytearray()

    def _add(self, key: str, item: dict[str, Any]) -> int:
        self.doc[key].append(item)
        return len(self.doc[key]) - 1

    def accessor(
        self, data: npt.NDArray[Any], *, target: Optional[int] = None, bounds: bool = False
    ) -> int:
        """An accessor, in a buffer view of its own at a 4-byte boundary: float rows become
        float32 SCALAR/VEC3/VEC4 elements, integers flat unsigned indices."""
        if data.dtype.kind == "f":
            rows, component = data.reshape(len(data), -1).astype("<f4"), _FLOAT
        else:
            wide = data.size and int(data.max()) >= 2**16
            rows = data.reshape(-1, 1).astype("<u4" if wide else "<u2")
            component = _UINT32 if wide else _UINT16
        self.bin += bytes(-len(self.bin) % 4)
        view: dict[str, Any] = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": rows.nbytes}
        if target is not None:
            view["target"] = target
        self.bin += rows.tobytes()
        accessor: dict[str, Any] = {
            "bufferView": self._add("bufferViews", view),
            "componentType": component,
            "count": len(rows),
            "type": _TYPES[rows.shape[1]],
        }
        if bounds:
            accessor["min"] = [float(v) for v in rows.min(axis=0)]
            accessor["max"] = [float(v) for v in rows.max(axis=0)]
        return self._add("accessors", accessor)

    def material(self, name: str, srgb: tuple[float, float, float]) -> int:
        """An opaque, rough, non-metallic material of the sRGB colour ``srgb``."""
        c = np.asarray(srgb)
        linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
        pbr = {
            "baseColorFactor": [*(round(float(v), 4) for v in linear), 1.0],
            "metallicFactor": 0.0,
            "roughnessFactor": 0.7,
        }
        return self._add("materials", {"name": name, "pbrMetallicRoughness": pbr})

    def mesh(self, name: str, mesh: _Mesh, material: int) -> int:
        """A one-primitive triangle mesh."""
        primitive = {
            "attributes": {
                "POSITION": self.accessor(mesh.positions, target=_ARRAY_BUFFER, bounds=True),
                "NORMAL": self.accessor(mesh.normals, target=_ARRAY_BUFFER),
            },
            "indices": self.accessor(mesh.triangles, target=_ELEMENT_ARRAY_BUFFER),
            "material": material,
            "mode": 4,
        }
        return self._add("meshes", {"name": name, "primitives": [primitive]})

    def node(self, name: str, mesh: int, pose: F64) -> int:
        """A node showing ``mesh`` at ``pose`` (x y z qx qy qz qw, simulation frame)."""
        p = pose.astype(np.float32)
        q = p[3:] / np.linalg.norm(p[3:])
        trs = {"translation": [float(v) for v in p[:3]], "rotation": [float(v) for v in q]}
        return self._add("nodes", {"name": name, "mesh": mesh, **trs})

    def root(self, children: Sequence[int]) -> int:
        """The Z-up to Y-up root node over ``children``."""
        extras = {"frame": "simulation: x forward, y left, z up, metres"}
        node = {"name": ROOT_NODE, "rotation": _Z_UP_TO_Y_UP, "children": list(children)}
        return self._add("nodes", {**node, "extras": extras})

    def animation(self, name: str, time_s: F64, nodes: Sequence[int], tracks: F64) -> None:
        """One LINEAR translation and rotation track per node; ``tracks`` is (T, nodes, 7)."""
        times = self.accessor(time_s, bounds=True)
        quats = tracks[..., 3:] / np.linalg.norm(tracks[..., 3:], axis=-1, keepdims=True)
        # q and -q are one rotation: keep consecutive keys in one hemisphere so that a viewer's
        # slerp never turns the long way between two steps.
        dots = np.einsum("tnk,tnk->tn", quats[1:], quats[:-1])
        signs = np.cumprod(np.where(dots < 0, -1.0, 1.0), axis=0)
        quats[1:] *= signs[..., None]
        samplers: list[dict[str, Any]] = []
        channels: list[dict[str, Any]] = []
        for k, node in enumerate(nodes):
            for path, values in (("translation", tracks[:, k, :3]), ("rotation", quats[:, k])):
                sampler = {
                    "input": times,
                    "output": self.accessor(values),
                    "interpolation": "LINEAR",
                }
                channels.append({"sampler": len(samplers), "target": {"node": node, "path": path}})
                samplers.append(sampler)
        self.doc["animations"] = [{"name": name, "samplers": samplers, "channels": channels}]

    def save(self, path: Path, root: int) -> Path:
        """Write the GLB container: header, JSON chunk (space padded), BIN chunk (zero padded)."""
        self.bin += bytes(-len(self.bin) % 4)
        self.doc["buffers"] = [{"byteLength": len(self.bin)}]
        self.doc["scenes"] = [{"name": "trial", "nodes": [root]}]
        self.doc["scene"] = 0
        text = json.dumps(self.doc, separators=(",", ":")).encode("utf-8")
        text += b" " * (-len(text) % 4)
        length = 12 + 8 + len(text) + 8 + len(self.bin)
        make_dir(path.parent)
        with naming(path), open(path, "wb") as out:
            out.write(_MAGIC + struct.pack("<II", 2, length))
            out.write(struct.pack("<II", len(text), _JSON_CHUNK) + text)
            out.write(struct.pack("<II", len(self.bin), _BIN_CHUNK) + bytes(self.bin))
        return path


# --- reading --------------------------------------------------------------------------------


def read_glb(path: PathLike) -> tuple[dict[str, Any], bytes]:
    """The JSON document and the BIN chunk (``b""`` if none) of a glTF 2.0 binary.

    GltfError unless the file has the ``glTF`` magic, version 2, its own length in the header,
    a JSON chunk first and, if any, a BIN chunk second, all within the file.
    """
    shown = os.fspath(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise GltfError(f"cannot read {shown!r}: {exc.strerror}") from None
    if len(data) < 20 or data[:4] != _MAGIC:
        raise GltfError(f"{shown!r} is not a glTF binary: no 'glTF' magic")
    version, length = struct.unpack_from("<II", data, 4)
    if version != 2:
        raise GltfError(f"{shown!r} is glTF version {version}, not 2")
    if length != len(data):
        raise GltfError(f"{shown!r} says it is {length} bytes long but has {len(data)}")
    chunks: list[tuple[int, bytes]] = []
    offset = 12
    while offset < length:
        if offset + 8 > length:
            raise GltfError(f"{shown!r} ends inside a chunk header")
        size, kind = struct.unpack_from("<II", data, offset)
        if offset + 8 + size > length:
            raise GltfError(f"{shown!r} has a chunk running past the end of the file")
        chunks.append((kind, data[offset + 8 : offset + 8 + size]))
        offset += 8 + size
    if not chunks or chunks[0][0] != _JSON_CHUNK:
        raise GltfError(f"{shown!r} does not start with a JSON chunk")
    if len(chunks) > 1 and chunks[1][0] != _BIN_CHUNK:
        raise GltfError(f"{shown!r} has a second chunk that is not BIN")
    try:
        doc = json.loads(chunks[0][1].decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise GltfError(f"{shown!r} has an unreadable JSON chunk: {exc}") from None
    if not isinstance(doc, dict):
        raise GltfError(f"{shown!r} has a JSON chunk that is not an object")
    return doc, chunks[1][1] if len(chunks) > 1 else b""


# --- geometry -------------------------------------------------------------------------------


def _matrices(q: F64) -> F64:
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


def _parents(names: Sequence[str], links: Sequence[Mapping[str, Any]]) -> list[Optional[int]]:
    """Each recorded link's parent (an index into ``names``; None: the torso), from the
    core's link tree (``model_info(...)["links"]``); a link the model does not have (a
    hand-made record) hangs on the link before it."""
    index = {name: i for i, name in enumerate(names)}
    parent_of = {
        str(link["name"]): None if link["parent"] is None else str(links[link["parent"]]["name"])
        for link in links
    }
    out: list[Optional[int]] = []
    for i, name in enumerate(names):
        if name not in parent_of:
            out.append(i - 1 if i else None)
            continue
        parent = parent_of[name]
        out.append(None if parent is None else index.get(parent))
    return out


def _link_meshes(
    names: Sequence[str],
    poses: F64,
    body: Mapping[str, Any],
    palm: int,
    parents: Sequence[Optional[int]],
) -> list[_Mesh]:
    """Each link's mesh in its own frame, from where its relatives are at one step."""
    rot = _matrices(poses[:, 3:])
    origin = poses[:, :3]

    def local(i: int, j: int) -> F64:
        return np.asarray(rot[i].T @ (origin[j] - origin[i]))

    meshes = []
    radius = float(body["upper_arm_radius_m"])
    for i in range(len(names)):
        r = radius if i < palm else _DIGIT_RADIUS_M
        kids = [local(i, j) for j in range(len(names)) if parents[j] == i]
        if len(kids) > 1:
            points = np.vstack([np.zeros(3), *kids])
            lo, hi = points.min(axis=0), points.max(axis=0)
            meshes.append(_box((lo + hi) / 2, (hi - lo) / 2 + _DIGIT_RADIUS_M))
            continue
        if kids and np.linalg.norm(kids[0]) > _SAME_ORIGIN_M:
            meshes.append(_capsule(kids[0], r))
            # The first arm segment is the upper arm; every later one is forearm-thick.
            radius = float(body["forearm_radius_m"])
            continue
        up = parents[i]
        while up is not None and np.linalg.norm(origin[i] - origin[up]) <= _SAME_ORIGIN_M:
            up = parents[up]
        if kids or up is None:
            meshes.append(_capsule(np.zeros(3), r))
        else:
            meshes.append(_capsule(-_TIP_FRACTION * local(i, up), r))
    return meshes


def _sphere_rings(radius: float, length: float) -> _Mesh:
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
    return _Mesh(np.vstack(centres) + radius * n, n, np.vstack(tris).astype(np.int64))


def _turned(mesh: _Mesh, matrix: F64, offset: Optional[F64] = None) -> _Mesh:
    """``mesh`` rotated by ``matrix`` and moved by ``offset``."""
    moved = mesh.positions @ matrix.T + (0.0 if offset is None else offset)
    return _Mesh(moved, mesh.normals @ matrix.T, mesh.triangles)


def _capsule(end: F64, radius: float) -> _Mesh:
    """A capsule of ``radius`` from the origin to ``end`` (a ball if ``end`` is 0)."""
    length = float(np.linalg.norm(end))
    if length == 0:
        return _sphere_rings(radius, 0.0)
    axis = end / length
    helper = np.eye(3)[0] if abs(axis[0]) < 0.9 else np.eye(3)[1]
    e1 = np.cross(helper, axis)
    e1 /= np.linalg.norm(e1)
    frame = np.column_stack([e1, np.cross(axis, e1), axis])
    return _turned(_sphere_rings(radius, length), frame)


def _box(centre: F64, half: F64) -> _Mesh:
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
    return _Mesh(np.vstack(positions), np.vstack(normals), np.array(tris, dtype=np.int64))


def _cylinder(radius: float, height: float) -> _Mesh:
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
    return _Mesh(np.vstack(positions), np.vstack(normals), np.vstack(tris).astype(np.int64))


#: Rapier's cylinders and capsules lie along their body's y axis: +z -> +y.
_Z_TO_Y = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def _object_mesh(kind: Optional[str], scene: Mapping[str, Any]) -> _Mesh:
    """The object in its body's frame: the scene's test object if any, else ``kind``."""
    if not scene.get("test_object") and kind not in (None, "sphere", "cylinder"):
        raise GltfError(f"unknown object kind {kind!r}; allowed: sphere, cylinder")
    obj = trial_object(scene, kind)
    shape, size = obj["shape"], obj["size_m"]
    if shape == "sphere":
        return _capsule(np.zeros(3), size[0])
    if shape == "cylinder":
        return _turned(_cylinder(size[0], size[1]), _Z_TO_Y)
    if shape == "box":
        return _box(np.zeros(3), np.asarray(size) / 2)
    if shape == "capsule":
        straight = size[1] - 2 * size[0]
        return _turned(
            _sphere_rings(size[0], straight), _Z_TO_Y, np.array([0.0, -straight / 2, 0.0])
        )
    if shape == "ellipsoid":
        unit = _sphere_rings(1.0, 0.0)
        radii = np.asarray(size)
        n = unit.normals / radii
        return _Mesh(
            unit.positions * radii, n / np.linalg.norm(n, axis=1, keepdims=True), unit.triangles
        )
    raise GltfError(f"unknown test object shape {shape!r}")


def _table(scene: Mapping[str, Any], half_thickness_m: float) -> tuple[_Mesh, F64]:
    """The table slab, centred on its node, and the node's pose."""
    hx, hy = (float(v) for v in scene["table_half_extents_m"])
    cx, cy = (float(v) for v in scene["table_centre_xy_m"])
    half = np.array([hx, hy, half_thickness_m])
    top = float(scene["table_top_z_m"])
    pose = np.array([cx, cy, top - half_thickness_m, 0.0, 0.0, 0.0, 1.0])
    return _box(np.zeros(3), half), pose
