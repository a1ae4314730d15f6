"""The geometry a trial's metrics need besides its trace: the scene, the touch parts' link
shapes, the digit tips and the object, and the lowest points of those shapes at given poses."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from prehension_rs._native import Config, model_info
from prehension_rs.behaviour.definitions import ARM_STILL, LIFT_JOINTS
from prehension_rs.config import ConfigSource, trial_scene_object
from prehension_rs.trace import rotation_matrices

__all__ = ["F64", "TrialGeometry", "link_shape_bottom", "object_bottom", "trial_geometry"]

F64 = npt.NDArray[np.float64]


@dataclass(frozen=True)
class TrialGeometry:
    """What the metrics need besides the trace: the scene, the link shapes and the protocol."""

    #: Height of the table top, m.
    table_top_z_m: float
    #: Index of the palm's link in the trace's links.
    palm_link: int
    #: Trace link index of each joint of ``ARM_STILL`` and of ``LIFT_JOINTS`` by name.
    joints: Mapping[str, int]
    #: The colliders of the touch parts' links: (link index, shape dict in the link's frame).
    hand_shapes: tuple[tuple[int, Mapping[str, Any]], ...]
    #: The last link of each digit (thumb, index, middle, ring, pinky) and a point on its
    #: collider in that link's frame, m.
    digit_tips: tuple[tuple[int, tuple[float, float, float]], ...]
    #: The trial's object: ``shape`` and ``size_m``.
    object: Mapping[str, Any]
    #: First scored step (``trials.score_from_step``).
    score_from_step: int


def trial_geometry(config: ConfigSource, trial: int) -> TrialGeometry:
    """The geometry of trial ``trial`` under the resolved ``config``, from the core's model
    (``model_info``): link tree with shapes, scene, the trial's object."""
    config = Config(config)
    info = model_info(config)
    doc = config.to_dict()
    links = info["links"]
    names = [str(link["name"]) for link in links]
    scene = info["scene"]
    trial_object = trial_scene_object(scene, trial)  # before any work
    palm = scene["palm_link"]
    if palm is None:  # a model without a hand: nothing here can be measured
        raise ValueError("the model has no palm link")
    palm_index = names.index(palm)
    hand_shapes: list[tuple[int, Mapping[str, Any]]] = []
    tips: dict[int, tuple[int, tuple[float, float, float]]] = {}
    for i, link in enumerate(links):
        touch_sensor = link.get("touch_sensor")
        if touch_sensor is None:
            continue
        anchor = np.asarray(link["anchor_m"], dtype=np.float64)
        local = [_to_link_frame(shape, anchor) for shape in link["shapes"]]
        hand_shapes += [(i, shape) for shape in local]
        sensor = int(touch_sensor)
        if sensor < 5 and local:  # a digit: its last link with a shape is its tip
            x, y, z = (float(v) for v in _shape_centre(local[0]))
            tips[sensor] = (i, (x, y, z))
    return TrialGeometry(
        table_top_z_m=float(scene["table_top_z_m"]),
        palm_link=palm_index,
        joints={n: names.index(n) for n in (*ARM_STILL, *LIFT_JOINTS)},
        hand_shapes=tuple(hand_shapes),
        digit_tips=tuple(tips[k] for k in sorted(tips)),
        object=trial_object,
        score_from_step=int(doc["trials"]["score_from_step"]),
    )


def _to_link_frame(shape: Mapping[str, Any], anchor: F64) -> dict[str, Any]:
    """A shape of ``model_info`` (zero-posture world frame, where every link body has the
    identity orientation and its origin on its anchor) in its link's frame."""
    out = dict(shape)
    for key in ("centre_m", "a_m", "b_m"):
        if key in out:
            out[key] = np.asarray(out[key], dtype=np.float64) - anchor
    return out


def _shape_centre(shape: Mapping[str, Any]) -> F64:
    if shape["kind"] == "capsule":
        ends = np.asarray(shape["a_m"], dtype=np.float64) + np.asarray(shape["b_m"])
        return np.asarray(0.5 * ends, dtype=np.float64)
    return np.asarray(shape["centre_m"], dtype=np.float64)


def link_shape_bottom(shape: Mapping[str, Any], pose: F64) -> F64:
    """(T,) the lowest z of a link collider (in its link's frame) at the link's poses (T, 7)."""
    rot = rotation_matrices(pose[:, 3:])
    row = rot[:, 2, :]  # z of each body axis
    kind = shape["kind"]
    if kind == "capsule":
        a = pose[:, 2] + row @ np.asarray(shape["a_m"])
        b = pose[:, 2] + row @ np.asarray(shape["b_m"])
        return np.asarray(np.minimum(a, b) - float(shape["radius_m"]))
    centre = pose[:, 2] + row @ np.asarray(shape["centre_m"])
    if kind == "ball":
        return np.asarray(centre - float(shape["radius_m"]))
    if kind == "cuboid":
        c, s = np.cos(float(shape["rot_y_rad"])), np.sin(float(shape["rot_y_rad"]))
        turn = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        return np.asarray(centre - np.abs(row @ turn) @ np.asarray(shape["half_m"]))
    if kind == "ellipsoid":
        radii = np.asarray(shape["radii_m"])
        return np.asarray(centre - np.sqrt(((row * radii) ** 2).sum(axis=1)))
    raise ValueError(f"unknown link shape {kind!r}")


def object_bottom(pose: F64, obj: Mapping[str, Any]) -> F64:
    """(T,) the lowest z of the object (``shape``, ``size_m``) at its poses (T, 7); cylinders
    and capsules lie along their body's y axis, as Rapier's."""
    row = rotation_matrices(pose[:, 3:])[:, 2, :]
    z = pose[:, 2]
    size = [float(v) for v in obj["size_m"]]
    shape = obj["shape"]
    if shape == "sphere":
        return np.asarray(z - size[0])
    if shape == "cylinder":
        az = np.abs(row[:, 1])
        return np.asarray(z - 0.5 * size[1] * az - size[0] * np.sqrt(np.maximum(1 - az**2, 0)))
    if shape == "capsule":
        return np.asarray(z - 0.5 * (size[1] - 2 * size[0]) * np.abs(row[:, 1]) - size[0])
    if shape == "box":
        return np.asarray(z - np.abs(row) @ (0.5 * np.asarray(size)))
    if shape == "ellipsoid":
        return np.asarray(z - np.sqrt(((row * np.asarray(size)) ** 2).sum(axis=1)))
    raise ValueError(f"unknown object shape {shape!r}")
