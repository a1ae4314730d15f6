"""Issue 14, item 3: ``model_info`` carries the link tree, the sensor layout and the scene's
geometry, and the plots and the glTF export read them instead of restating them."""

from __future__ import annotations

from prehension_rs import default_config_toml, model_info
from prehension_rs.gltf import _parents
from prehension_rs.viz._common import _sensor_group


def test_the_link_tree_has_parents_before_children_and_shapes() -> None:
    info = model_info(default_config_toml())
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
    info = model_info(default_config_toml())
    names = [link["name"] for link in info["links"]]
    palm = names.index(info["scene"]["palm_link"])
    parents = _parents(names, info["links"])
    assert parents[: palm + 1] == [None, *range(palm)]  # the arm: one chain
    firsts = [i for i in range(palm + 1, len(names)) if parents[i] == palm]
    assert sorted(names[i].split("_")[0] for i in firsts) == sorted(
        ["index", "middle", "ring", "pinky", "thumb"]
    )


def test_the_sensor_layout_is_the_networks() -> None:
    info = model_info(default_config_toml())
    groups = info["sensors"]
    assert [g["name"] for g in groups] == ["vision", "arm_proprio", "hand_proprio", "touch"]
    assert sum(g["size"] for g in groups) == info["n_sensors"] == 21
    assert _sensor_group("hand_proprio") == slice(10, 15)
    assert _sensor_group("touch") == slice(15, 21)


def test_the_scene_geometry() -> None:
    info = model_info(default_config_toml())
    scene = info["scene"]
    assert scene["palm_link"] == "wrist_abduction"
    assert scene["table_half_thickness_m"] > 0
    assert isinstance(scene["table_top_z_m"], float)


def test_each_trials_object_is_the_cores() -> None:
    """Issue 14 (one object vocabulary): the training sphere and cylinder are object specs
    made from the scene's keys, cycled by ``trials.objects``; a ``scene.test_object``
    replaces them in every trial. Python reads them, it does not re-derive them."""
    from prehension_rs import resolve_config
    from prehension_rs.analysis import trial_object, trial_objects

    text = resolve_config(
        '[scene]\nsphere_radius_m = 0.025\n[trials]\nobjects = ["cylinder", "sphere", "sphere"]\n'
    )
    objects = trial_objects(text)
    assert len(objects) == model_info(text)["n_trials"] == 18
    cylinder = {"name": "cylinder", "shape": "cylinder", "size_m": [0.02, 0.06]}
    sphere = {"name": "sphere", "shape": "sphere", "size_m": [0.025]}
    assert objects[:4] == [cylinder, sphere, sphere, cylinder]
    cube = {"name": "cube", "shape": "box", "size_m": [0.04, 0.04, 0.04]}
    boxed = resolve_config(
        '[scene]\ntest_object = { name = "cube", shape = "box", size_m = [0.04, 0.04, 0.04] }\n'
    )
    assert trial_objects(boxed) == [cube] * 18
    scene = {"sphere_radius_m": 0.025, "cylinder_height_m": 0.07}
    assert trial_object(scene, "cylinder") == {**cylinder, "size_m": [0.02, 0.07]}
    assert trial_object(scene, None) == sphere
    assert trial_object({**scene, "test_object": cube}, "cylinder") == cube
