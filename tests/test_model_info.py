"""Issue 14, item 3: ``model_info`` carries the link tree, the sensor layout and the scene's
geometry, and the plots and the glTF export read them instead of restating them."""

from __future__ import annotations

from typing import Any

from prehension_rs import Config, model_info
from prehension_rs.viz._common import _sensor_group, link_parents


def test_the_link_tree_has_parents_before_children_and_shapes() -> None:
    info = model_info(Config().to_toml())
    links = info["links"]
    assert [link["name"] for link in links] == [d["name"] for d in info["dofs"]]
    for i, link in enumerate(links):
        assert link["parent"] is None or 0 <= link["parent"] < i, link["name"]
        for shape in link["shapes"]:
            assert shape["kind"] in ("ball", "capsule", "cuboid", "ellipsoid")
    assert links[0]["parent"] is None
    # Spacers have no shape; every segment of model_info has at least one.
    shaped = {link["name"] for link in links if link["shapes"]}
    assert shaped == {s["name"] for s in info["segments"]}
    # The touch sensors: five digits and palm + wrist.
    assert {link["touch_sensor"] for link in links} - {None} == set(range(6))


def test_each_digit_hangs_on_the_palm() -> None:
    info = model_info(Config().to_toml())
    names = [link["name"] for link in info["links"]]
    palm = names.index(info["scene"]["palm_link"])
    parents = link_parents(names, info["links"])
    assert parents[: palm + 1] == [None, *range(palm)]  # the arm: one chain
    firsts = [i for i in range(palm + 1, len(names)) if parents[i] == palm]
    assert sorted(names[i].split("_")[0] for i in firsts) == sorted(
        ["index", "middle", "ring", "pinky", "thumb"]
    )


def test_the_sensor_layout_is_the_networks() -> None:
    info = model_info(Config().to_toml())
    groups = info["sensors"]
    assert [g["name"] for g in groups] == ["vision", "arm_proprio", "hand_proprio", "touch"]
    assert sum(g["size"] for g in groups) == info["n_sensors"] == 21
    assert _sensor_group("hand_proprio") == slice(10, 15)
    assert _sensor_group("touch") == slice(15, 21)


def test_the_scene_geometry() -> None:
    info = model_info(Config().to_toml())
    scene = info["scene"]
    assert scene["palm_link"] == "wrist_abduction"
    assert scene["table_half_thickness_m"] > 0
    assert isinstance(scene["table_top_z_m"], float)


def test_each_trials_object_is_the_cores() -> None:
    """Issue 14 (one object vocabulary): the training sphere and cylinder are object specs
    made from the scene's keys, cycled by ``trials.objects``; a ``scene.test_object``
    replaces them in every trial. Python reads them, it does not re-derive them."""
    from prehension_rs import Config
    from prehension_rs.analysis import trial_object, trial_objects

    text = Config(
        '[scene]\nsphere_radius_m = 0.025\n[trials]\nobjects = ["cylinder", "sphere", "sphere"]\n'
    ).to_toml()
    objects = trial_objects(text)
    assert len(objects) == model_info(text)["n_trials"] == 18
    cylinder = {"name": "cylinder", "shape": "cylinder", "size_m": [0.02, 0.06]}
    sphere = {"name": "sphere", "shape": "sphere", "size_m": [0.025]}
    assert objects[:4] == [cylinder, sphere, sphere, cylinder]
    cube = {"name": "cube", "shape": "box", "size_m": [0.04, 0.04, 0.04]}
    boxed = Config(
        '[scene]\ntest_object = { name = "cube", shape = "box", size_m = [0.04, 0.04, 0.04] }\n'
    ).to_toml()
    assert trial_objects(boxed) == [cube] * 18
    scene = {"sphere_radius_m": 0.025, "cylinder_height_m": 0.07}
    assert trial_object(scene, "cylinder") == {**cylinder, "size_m": [0.02, 0.07]}
    assert trial_object(scene, None) == sphere
    assert trial_object({**scene, "test_object": cube}, "cylinder") == cube


def test_the_skeleton_follows_the_cores_link_tree() -> None:
    """Issue 14 item 4: the 3-D skeleton joins each link to its parent in ``model_info``'s
    tree (no chains of names): another tree draws other segments."""
    import numpy as np

    from prehension_rs.viz.geometry import skeleton

    info = model_info(Config().to_toml())
    links = [dict(link) for link in info["links"]]
    names = [link["name"] for link in links]
    # Spread the zero posture's origins so that no two links share one.
    poses = np.zeros((len(names), 7))
    poses[:, 3:] = [0.0, 0.0, 0.0, 1.0]
    poses[:, 0] = np.arange(len(names)) * 0.01

    def joins(segments: list[Any]) -> set[tuple[int, Any]]:
        """(link, link) per segment between two origins, (link, None) per tip."""
        out: set[tuple[int, Any]] = set()
        for a, b, _ in segments:
            ia, ib = a[0] / 0.01, b[0] / 0.01
            out.add((round(ia), round(ib) if abs(ib - round(ib)) < 1e-9 else None))
        return out

    segs, palm = skeleton(names, poses)
    joined = joins(segs)
    parents = link_parents(names, links)
    edges = {(p, i) for i, p in enumerate(parents) if p is not None}
    assert edges <= joined
    assert len(joined - edges) == 5  # the rest: one tip per digit, on its last link
    leaves = set(range(len(names))) - {p for p in parents if p is not None}
    assert joined - edges == {(leaf, None) for leaf in leaves}
    assert palm is not None and palm.shape == (4, 3)
    # Hang the index finger's PIP straight on the palm: the skeleton draws that instead.
    pip, mp = names.index("index_pip_flexion"), names.index("index_mp_flexion")
    wrist = names.index(info["scene"]["palm_link"])
    links[pip]["parent"] = wrist
    moved = joins(skeleton(names, poses, links)[0])
    assert (wrist, pip) in moved and (mp, pip) not in moved
