"""Kinematics of a recorded trace (``Evaluator.record``), shared by the figures
(:mod:`prehension_rs.viz`) and the behaviour measures (:mod:`prehension_rs.behaviour`):
the rotation of a pose's unit quaternion and the hand's speed. numpy over recorded poses;
nothing here steps the physics."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["hand_speed", "rotation_matrices"]

F64 = npt.NDArray[np.float64]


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


def hand_speed(record: Mapping[str, Any], palm_link: int) -> F64:
    """(T,) the hand's speed (m/s) at the end of each step: the palm link origin's mean
    speed over the step; NaN at step 0 (its start is not recorded)."""
    t = np.asarray(record["time_s"], dtype=np.float64)
    p = np.asarray(record["link_poses"], dtype=np.float64)[:, palm_link, :3]
    speed = np.full(len(t), np.nan)
    if len(t) > 1:
        speed[1:] = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)
    return speed
