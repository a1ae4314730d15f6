"""The glTF export of a recorded trial, read back byte by byte: the GLB container, one node per
link, the object and the table, one animation that replays the record exactly, and link meshes
that are the core's collider shapes where the simulation has them."""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from prehension_rs import Config, Evaluator, PrehensionError, model_info
from prehension_rs.errors import GltfError
from prehension_rs.trace import rotation_matrices
from prehension_rs.viz._mesh import link_mesh
from prehension_rs.viz.gltf import OBJECT_NODE, ROOT_NODE, TABLE_NODE, read_glb, write_glb

STEPS = 12
TRIALS = {"count": 2, "steps": STEPS, "score_from_step": 6}
CONFIG = Config({"trials": TRIALS})
#: The massless links between two DOFs of one joint: no collider, so no mesh.
SPACERS = {"shoulder_flexion", "elbow_flexion", "thumb_mpa_abduction"}
DTYPES = {5126: np.float32, 5125: np.uint32, 5123: np.uint16}
WIDTHS = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}

#: A record, its .glb, and the JSON and BIN chunks read back from it.
Exported = tuple[dict[str, Any], Path, dict[str, Any], bytes]


@pytest.fixture(scope="module", params=[(0, "sphere"), (1, "cylinder")], ids=lambda p: p[1])
def exported(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Exported:
    """A real recorded trial (random genome, so the arm moves), exported as ``<kind>.glb``
    and read back."""
    trial, kind = request.param
    record = recorded(CONFIG, trial)
    path = write_glb(
        record, tmp_path_factory.mktemp("gltf") / f"{kind}.glb", object_kind=kind, config=CONFIG
    )
    doc, bin_chunk = read_glb(path)
    return record, path, doc, bin_chunk


def recorded(config: Config, trial: int) -> dict[str, Any]:
    """Trial ``trial`` of a random genome (so the arm moves) recorded under ``config``."""
    evaluator = Evaluator(config, 1)
    genome = np.random.default_rng(3).integers(0, 2**16, evaluator.n_params, dtype=np.uint16)
    return evaluator.record(genome, trial)


def accessor(doc: dict[str, Any], bin_chunk: bytes, index: int) -> npt.NDArray[Any]:
    """An accessor's elements as a (count, width) array, decoded from the BIN chunk."""
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    width = WIDTHS[acc["type"]]
    start = view["byteOffset"] + acc.get("byteOffset", 0)
    data = np.frombuffer(
        bin_chunk, dtype=DTYPES[acc["componentType"]], count=acc["count"] * width, offset=start
    )
    return data.reshape(acc["count"], width)


def nodes_by_name(doc: dict[str, Any]) -> dict[str, int]:
    return {node["name"]: i for i, node in enumerate(doc["nodes"])}


def test_glb_container(exported: Exported) -> None:
    _, path, doc, bin_chunk = exported
    data = path.read_bytes()
    magic, version, length = struct.unpack_from("<4sII", data)
    assert (magic, version, length) == (b"glTF", 2, len(data))
    json_length, json_type = struct.unpack_from("<II", data, 12)
    bin_length, bin_type = struct.unpack_from("<II", data, 20 + json_length)
    assert (json_type, bin_type) == (0x4E4F534A, 0x004E4942)
    assert json_length % 4 == 0 and bin_length % 4 == 0
    assert 12 + 8 + json_length + 8 + bin_length == len(data)
    assert doc["asset"]["version"] == "2.0"
    assert doc["buffers"] == [{"byteLength": len(bin_chunk)}]


def test_one_node_per_link_plus_object_and_table(exported: Exported) -> None:
    record, _, doc, _ = exported
    names = list(record["link_names"])
    assert len(names) == 27
    by_name = nodes_by_name(doc)
    assert len(by_name) == len(doc["nodes"]) == 27 + 3
    in_hand = {link["name"]: link["in_hand"] for link in model_info(CONFIG)["links"]}
    expected = {**{n: "hand" if in_hand[n] else "arm" for n in names}, OBJECT_NODE: "object"}
    for name in [*names, OBJECT_NODE, TABLE_NODE]:
        node = doc["nodes"][by_name[name]]
        assert "children" not in node, name  # world poses: no hierarchy among the parts
        if name in SPACERS:
            assert "mesh" not in node, name
            continue
        primitive = doc["meshes"][node["mesh"]]["primitives"][0]
        assert {"POSITION", "NORMAL"} <= set(primitive["attributes"]) and "indices" in primitive
        material = doc["materials"][primitive["material"]]
        assert "baseColorFactor" in material["pbrMetallicRoughness"]
        assert material["name"] == expected.get(name, "table"), name
    materials = {m["name"] for m in doc["materials"]}
    assert materials == {"arm", "hand", "object", "table"}
    # One root turns the Z-up simulation into glTF's Y-up and holds every part.
    root = doc["nodes"][by_name[ROOT_NODE]]
    assert doc["scenes"][doc["scene"]]["nodes"] == [by_name[ROOT_NODE]]
    assert sorted(root["children"]) == sorted(v for k, v in by_name.items() if k != ROOT_NODE)
    np.testing.assert_allclose(root["rotation"], [-np.sqrt(0.5), 0, 0, np.sqrt(0.5)])


def test_animation_replays_the_record(exported: Exported) -> None:
    record, _, doc, bin_chunk = exported
    time_s = np.asarray(record["time_s"])
    poses = np.asarray(record["link_poses"])
    tracks = np.concatenate([poses, np.asarray(record["object_pose"])[:, None]], axis=1)
    assert len(time_s) == STEPS
    (animation,) = doc["animations"]
    by_name = nodes_by_name(doc)
    targets = {(c["target"]["node"], c["target"]["path"]): c for c in animation["channels"]}
    assert len(targets) == len(animation["channels"]) == 2 * 28
    for k, name in enumerate([*record["link_names"], OBJECT_NODE]):
        for path, width in (("translation", 3), ("rotation", 4)):
            sampler = animation["samplers"][targets[by_name[name], path]["sampler"]]
            assert sampler["interpolation"] == "LINEAR"
            times = doc["accessors"][sampler["input"]]
            assert times["count"] == STEPS and times["type"] == "SCALAR"
            assert times["min"] == [float(np.float32(time_s[0]))]
            assert times["max"] == [float(np.float32(time_s[-1]))]
            np.testing.assert_array_equal(
                accessor(doc, bin_chunk, sampler["input"])[:, 0], time_s.astype(np.float32)
            )
            out = doc["accessors"][sampler["output"]]
            assert (out["count"], out["componentType"], out["type"]) == (STEPS, 5126, f"VEC{width}")
            values = accessor(doc, bin_chunk, sampler["output"])
            if path == "translation":
                np.testing.assert_array_equal(values, tracks[:, k, :3].astype(np.float32))
            else:
                np.testing.assert_allclose(np.linalg.norm(values, axis=1), 1.0, atol=1e-6)
                # Rotations are the record's up to the sign (q and -q are one rotation).
                sign = np.sign(np.sum(values * tracks[:, k, 3:], axis=1))[:, None]
                np.testing.assert_allclose(values * sign, tracks[:, k, 3:], atol=1e-6)
                assert np.all(np.sum(values[1:] * values[:-1], axis=1) > 0)
    # The arm did move, so the checks above compared moving data.
    assert np.ptp(poses[:, -1, :3], axis=0).max() > 1e-4


def test_scene_stands_upright(exported: Exported) -> None:
    _, path, doc, bin_chunk = exported
    by_name = nodes_by_name(doc)
    scene = CONFIG.get("scene")
    # The object's first position in the file, turned by the root node's rotation: glTF's up
    # is +y, so its height above the table is its y.
    (animation,) = doc["animations"]
    channel = next(
        c
        for c in animation["channels"]
        if c["target"] == {"node": by_name[OBJECT_NODE], "path": "translation"}
    )
    start = accessor(doc, bin_chunk, animation["samplers"][channel["sampler"]]["output"])[0]
    qx, qy, qz, qw = doc["nodes"][by_name[ROOT_NODE]]["rotation"]
    u = np.array([qx, qy, qz])
    upright = start + 2.0 * np.cross(u, np.cross(u, start) + qw * start)
    assert upright[1] > scene["table_top_z_m"]
    assert upright[1] == pytest.approx(np.asarray(exported[0]["object_pose"])[0, 2], abs=1e-6)
    table = doc["nodes"][by_name[TABLE_NODE]]
    table_mesh = doc["meshes"][table["mesh"]]["primitives"][0]["attributes"]["POSITION"]
    top = table["translation"][2] + doc["accessors"][table_mesh]["max"][2]
    assert top == pytest.approx(scene["table_top_z_m"], abs=1e-6)
    # The object's mesh has the scene's size; a cylinder stands along its body's y axis,
    # which the record's start orientation turns upright.
    mesh = doc["meshes"][doc["nodes"][by_name[OBJECT_NODE]]["mesh"]]["primitives"][0]
    extent = np.subtract(
        *(doc["accessors"][mesh["attributes"]["POSITION"]][k] for k in ("max", "min"))
    )
    if path.stem == "cylinder":  # the exported kind, not a guess from the mesh
        np.testing.assert_allclose(extent[1], scene["cylinder_height_m"], rtol=1e-6)
    else:
        np.testing.assert_allclose(extent, 2 * scene["sphere_radius_m"], rtol=1e-2)


def test_buffers_and_meshes_are_well_formed(exported: Exported) -> None:
    _, _, doc, bin_chunk = exported
    for view in doc["bufferViews"]:
        assert view["buffer"] == 0 and view["byteOffset"] % 4 == 0
        assert view["byteOffset"] + view["byteLength"] <= len(bin_chunk)
    for acc in doc["accessors"]:
        view = doc["bufferViews"][acc["bufferView"]]
        size = np.dtype(DTYPES[acc["componentType"]]).itemsize * WIDTHS[acc["type"]]
        assert acc["count"] * size <= view["byteLength"]
    for mesh in doc["meshes"]:
        (primitive,) = mesh["primitives"]
        pos_index = primitive["attributes"]["POSITION"]
        positions = accessor(doc, bin_chunk, pos_index)
        normals = accessor(doc, bin_chunk, primitive["attributes"]["NORMAL"])
        triangles = accessor(doc, bin_chunk, primitive["indices"]).reshape(-1, 3)
        assert triangles.max() < len(positions) and len(triangles) >= 12
        np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-6)
        assert doc["accessors"][pos_index]["min"] == positions.min(axis=0).tolist()
        assert doc["accessors"][pos_index]["max"] == positions.max(axis=0).tolist()
        # Counter-clockwise seen from outside: each face agrees with its vertex normals.
        p = positions[triangles].astype(np.float64)
        face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        assert np.all(np.linalg.norm(face, axis=1) > 0), mesh["name"]
        assert np.all(np.sum(face * normals[triangles].sum(axis=1), axis=1) > 0), mesh["name"]


# --- the links' shapes ----------------------------------------------------------------------


def chain(links: list[dict[str, Any]], angles: npt.NDArray[np.float64]) -> list[Any]:
    """Each link's rotation and origin from the joint angles, down the tree from the torso:
    a link turns by its angle about its axis (both in its parent's frame, which is the world's
    in the zero posture) at its anchor. The test's own forward kinematics, not the record's."""
    frames: list[Any] = []
    for link, angle in zip(links, angles):
        up = link["parent"]
        rot, origin, anchor = (np.eye(3), np.zeros(3), np.zeros(3)) if up is None else frames[up]
        k = np.asarray(link["axis"]) / np.linalg.norm(link["axis"])
        cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        turn = np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * cross @ cross
        here = np.asarray(link["anchor_m"], dtype=np.float64)
        frames.append((rot @ turn, origin + rot @ (here - anchor), here))
    return frames


def own_frame(shape: dict[str, Any], points: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``points`` (zero-posture world frame) in the frame of ``shape``: from its centre (a
    capsule's first end), along a cuboid's axes turned by ``rot_y_rad`` about +y."""
    start = np.asarray(shape.get("centre_m", shape.get("a_m")), dtype=np.float64)
    c, s = np.cos(shape.get("rot_y_rad", 0.0)), np.sin(shape.get("rot_y_rad", 0.0))
    turn = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.asarray((points - start) @ turn)


def gap_m(shape: dict[str, Any], points: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """How far each point is from the surface of ``shape`` (for an ellipsoid, an upper bound
    near the surface), in metres."""
    u = own_frame(shape, points)
    if shape["kind"] == "ball":
        return np.asarray(np.abs(np.linalg.norm(u, axis=1) - shape["radius_m"]))
    if shape["kind"] == "capsule":
        axis = np.subtract(shape["b_m"], shape["a_m"])
        t = np.clip(u @ axis / (axis @ axis), 0.0, 1.0)
        return np.asarray(np.abs(np.linalg.norm(u - t[:, None] * axis, axis=1) - shape["radius_m"]))
    if shape["kind"] == "cuboid":
        out = np.abs(u) - np.asarray(shape["half_m"])  # <= 0 inside, one of them 0 on a face
        return np.asarray(np.maximum(out.max(axis=1), 0) + np.abs(out.max(axis=1)))
    radii = np.asarray(shape["radii_m"])
    return np.asarray(np.abs(np.linalg.norm(u / radii, axis=1) - 1) * radii.max())


def reach(shape: dict[str, Any], points: npt.NDArray[np.float64]) -> tuple[Any, Any]:
    """The extremes of ``points`` in the frame of ``shape``, and the shape's own."""
    u = own_frame(shape, points)
    if shape["kind"] == "capsule":
        axis = np.subtract(shape["b_m"], shape["a_m"])
        t = u @ axis / np.linalg.norm(axis)
        r = shape["radius_m"]
        return (t.min(), t.max()), (-r, np.linalg.norm(axis) + r)
    size = {"ball": [shape.get("radius_m", 0.0)] * 3, "cuboid": shape.get("half_m")}
    half = np.asarray(size.get(shape["kind"], shape.get("radii_m")))
    return (u.min(axis=0), u.max(axis=0)), (-half, half)


#: The thumb turned out of the fingers' line, so that its boxes have a rot_y other than 0.
TURNED_THUMB = Config({"trials": TRIALS, "body": {"thumb_rest_angle_deg": 60.0}})


@pytest.mark.parametrize("config", [CONFIG, TURNED_THUMB], ids=["paper", "turned_thumb"])
def test_link_meshes_lie_on_the_core_shapes(config: Config) -> None:
    """At step 0 of a recorded trial, each link's mesh moved by the record's pose of the link
    lies on the link's collider shapes (``model_info``), placed by the joint angles; each
    shape is drawn whole, and the spacers have none."""
    record = recorded(config, 1)
    links = model_info(config)["links"]
    assert list(record["link_names"]) == [link["name"] for link in links]
    angles = np.asarray(record["joint_angles"])[0]
    assert np.abs(angles).max() > 0.5  # far from the zero posture, where the frames agree
    pose = np.asarray(record["link_poses"])[0]
    turned = [s for link in links for s in link["shapes"] if abs(s.get("rot_y_rad", 0.0)) > 1e-6]
    assert bool(turned) == (config is TURNED_THUMB)
    for link, (rot, origin, anchor), at in zip(links, chain(links, angles), pose):
        mesh = link_mesh(link)
        if mesh is None:
            assert link["name"] in SPACERS and not link["shapes"]
            continue
        np.testing.assert_allclose(at[:3], origin, rtol=0, atol=1e-12)
        world = mesh.positions @ rotation_matrices(at[3:]).T + at[:3]
        zero_posture = (world - origin) @ rot + anchor
        gaps = np.stack([gap_m(s, zero_posture) for s in link["shapes"]], axis=1)
        assert gaps.min(axis=1).max() < 1e-9, link["name"]
        for k, shape in enumerate(link["shapes"]):
            got, want = reach(shape, zero_posture[gaps[:, k] < 1e-9])
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-9, err_msg=link["name"])


def test_the_file_holds_the_link_meshes(exported: Exported) -> None:
    """Each link node's positions are its ``link_mesh`` (float32): what the shapes test
    checks is what a viewer draws."""
    record, _, doc, bin_chunk = exported
    links = {link["name"]: link for link in model_info(CONFIG)["links"]}
    by_name = nodes_by_name(doc)
    for name in record["link_names"]:
        node = doc["nodes"][by_name[name]]
        mesh = link_mesh(links[name])
        if mesh is None:
            continue
        attributes = doc["meshes"][node["mesh"]]["primitives"][0]["attributes"]
        positions = accessor(doc, bin_chunk, attributes["POSITION"])
        np.testing.assert_array_equal(positions, mesh.positions.astype(np.float32))


# --- bad input ------------------------------------------------------------------------------


def small_record() -> dict[str, Any]:
    """Two links of the model (the shoulder's ball and the spacer after it), three steps."""
    steps, links = 3, 2
    poses = np.zeros((steps, links, 7))
    poses[..., 6] = 1.0
    return {
        "link_names": ["shoulder_abduction", "shoulder_flexion"],
        "time_s": np.array([0.01, 0.02, 0.03]),
        "link_poses": poses,
        "object_pose": poses[:, 0].copy(),
    }


def test_a_consistent_small_record_is_accepted(tmp_path: Path) -> None:
    doc, _ = read_glb(write_glb(small_record(), tmp_path / "small.glb"))
    nodes = doc["nodes"][:3]
    assert [n["name"] for n in nodes] == ["shoulder_abduction", "shoulder_flexion", OBJECT_NODE]
    assert ["mesh" in n for n in nodes] == [True, False, True]


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ({"time_s": np.array([0.01, 0.02])}, "link_poses has shape"),
        ({"link_names": ["shoulder_abduction", "shoulder_flexion", "c"]}, "3 link names"),
        (
            {"link_names": ["shoulder_abduction", "hip"]},
            "link_names holds 'hip', not a link of the model; allowed: shoulder_abduction, ",
        ),
        ({"object_pose": np.zeros((2, 7))}, "object_pose has shape"),
        ({"time_s": np.array([0.01, 0.03, 0.02])}, "strictly increasing"),
        ({"time_s": np.array([0.01, np.nan, 0.03])}, "non-finite"),
        ({"link_poses": np.zeros((3, 2, 7))}, "unit quaternion"),
    ],
)
def test_inconsistent_records_raise(tmp_path: Path, change: dict[str, Any], needle: str) -> None:
    record = {**small_record(), **change}
    with pytest.raises(GltfError, match=needle) as info:
        write_glb(record, tmp_path / "bad.glb")
    assert isinstance(info.value, PrehensionError)
    assert not (tmp_path / "bad.glb").exists()


def test_missing_key_and_unknown_object_raise(tmp_path: Path) -> None:
    record = small_record()
    del record["object_pose"]
    with pytest.raises(GltfError, match="object_pose"):
        write_glb(record, tmp_path / "bad.glb")
    with pytest.raises(GltfError, match="unknown object kind 'cube'"):
        write_glb(small_record(), tmp_path / "bad.glb", object_kind="cube")


def test_read_glb_rejects_other_files(tmp_path: Path) -> None:
    good = write_glb(small_record(), tmp_path / "good.glb").read_bytes()
    cases = {
        "magic": b"glTX" + good[4:],
        "version 1": good[:4] + struct.pack("<I", 1) + good[8:],
        "bytes long": good[:-4],
        "JSON chunk": good[:16] + struct.pack("<I", 0x004E4942) + good[20:],
    }
    for needle, data in cases.items():
        path = tmp_path / "bad.glb"
        path.write_bytes(data)
        with pytest.raises(GltfError, match=needle):
            read_glb(path)
    with pytest.raises(GltfError, match="cannot read"):
        read_glb(tmp_path / "missing.glb")
