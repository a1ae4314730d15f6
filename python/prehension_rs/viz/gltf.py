"""An animated glTF 2.0 binary (``.glb``) of one recorded trial, for Blender, three.js or any
glTF viewer: the 27 links of the arm and hand, the object and the table.

The simulation is Z-up (x forward, y to the robot's left, z up, metres) and glTF is Y-up: every
node hangs, flat, under one root node that turns the simulation frame by -90 degrees about x.
The animation therefore holds the record's world poses unchanged (float32 translations in
metres, unit quaternions x y z w), one keyframe per control step at ``time_s``.

Each link's mesh is made of its real collider shapes (``model_info``'s balls, capsules, cuboids
and ellipsoids, the last drawn as the ideal ellipsoid that the core's convex hull is taken on),
moved from the zero-posture world frame into the link's body frame; the massless spacers
between the DOFs of one joint have no shapes, so their nodes have no mesh. The object and the
table have their real shapes and sizes too (the config's ``[scene]``). Nothing here simulates
anything.
"""

from __future__ import annotations

import json
import os
import struct
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, Any, Optional, Union

import numpy as np
import numpy.typing as npt

from prehension_rs._files import atomic_write, make_dir
from prehension_rs._native import __version__, model_info
from prehension_rs.analysis import trial_object
from prehension_rs.config import ConfigSource, as_config
from prehension_rs.errors import GltfError
from prehension_rs.viz._mesh import Mesh, box, link_mesh, object_mesh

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

#: Base colours, sRGB.
_COLOURS = {
    "arm": (0.30, 0.45, 0.69),
    "hand": (0.90, 0.90, 0.88),
    "object": (1.00, 0.50, 0.05),
    "table": (0.87, 0.72, 0.53),
}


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
    ``config`` is the run's config (a ``Config``, TOML text or a dict) for the object's, the
    table's and the arm's shapes; ``None`` means the paper's defaults. Returns ``path``.
    GltfError if the record is inconsistent (lengths, non-finite values, times not
    increasing), names a link the model does not have, or the object kind is unknown;
    ConfigError if ``config`` is not a valid config.
    """
    names, time_s, poses, object_pose = _checked(record)
    resolved = as_config(config)
    scene = resolved.get("scene")
    # The links' shapes and the table's thickness as the core builds them.
    info = model_info(resolved)
    links = {str(link["name"]): link for link in info["links"]}
    unknown = next((name for name in names if name not in links), None)
    if unknown is not None:
        raise GltfError(
            f"link_names holds {unknown!r}, not a link of the model; allowed: {', '.join(links)}"
        )
    gltf = _Builder()
    materials = {key: gltf.material(key, rgb) for key, rgb in _COLOURS.items()}
    nodes: list[int] = []
    for i, name in enumerate(names):
        mesh = link_mesh(links[name])
        part = materials["hand" if links[name]["in_hand"] else "arm"]
        shown = None if mesh is None else gltf.mesh(name, mesh, part)
        nodes.append(gltf.node(name, shown, poses[0, i]))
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

    def mesh(self, name: str, mesh: Mesh, material: int) -> int:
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

    def node(self, name: str, mesh: Optional[int], pose: F64) -> int:
        """A node at ``pose`` (x y z qx qy qz qw, simulation frame) showing ``mesh``, if any."""
        p = pose.astype(np.float32)
        q = p[3:] / np.linalg.norm(p[3:])
        trs = {"translation": [float(v) for v in p[:3]], "rotation": [float(v) for v in q]}
        shown = {} if mesh is None else {"mesh": mesh}
        return self._add("nodes", {"name": name, **shown, **trs})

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
        data = b"".join(
            (
                _MAGIC + struct.pack("<II", 2, length),
                struct.pack("<II", len(text), _JSON_CHUNK) + text,
                struct.pack("<II", len(self.bin), _BIN_CHUNK) + bytes(self.bin),
            )
        )

        def write(out: IO[bytes]) -> None:
            out.write(data)

        atomic_write(path, write)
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


def _object_mesh(kind: Optional[str], scene: Mapping[str, Any]) -> Mesh:
    """The object in its body's frame: the scene's test object if any, else ``kind``."""
    if not scene.get("test_object") and kind not in (None, "sphere", "cylinder"):
        raise GltfError(f"unknown object kind {kind!r}; allowed: sphere, cylinder")
    obj = trial_object(scene, kind)
    try:
        return object_mesh(obj["shape"], obj["size_m"])
    except ValueError:
        raise GltfError(f"unknown test object shape {obj['shape']!r}") from None


def _table(scene: Mapping[str, Any], half_thickness_m: float) -> tuple[Mesh, F64]:
    """The table slab, centred on its node, and the node's pose."""
    hx, hy = (float(v) for v in scene["table_half_extents_m"])
    cx, cy = (float(v) for v in scene["table_centre_xy_m"])
    half = np.array([hx, hy, half_thickness_m])
    top = float(scene["table_top_z_m"])
    pose = np.array([cx, cy, top - half_thickness_m, 0.0, 0.0, 0.0, 1.0])
    return box(np.zeros(3), half), pose
