"""The per-trial table of the behaviour: its columns and its CSV."""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Union

import numpy as np

from prehension_rs._files import atomic_write_text
from prehension_rs.behaviour.definitions import LIFT_JOINTS, TOUCH_PARTS

__all__ = ["BEHAVIOUR_COLUMNS", "write_behaviour_csv"]

#: Columns of ``behaviour_rKK.csv``: one row per trial (see the module docs for each).
BEHAVIOUR_COLUMNS: tuple[str, ...] = (
    "trial",
    "object",
    "fitness",
    "held",
    "grasp_steps",
    "peak_speed_m_s",
    "peak_time_s",
    "reach_start_s",
    "reach_end_s",
    "reach_duration_s",
    "first_contact",
    "object_contact_s",
    "object_arrival_frac",
    "object_step_frac",
    "table_contact_s",
    "table_arrival_frac",
    "table_step_frac",
    "decelerated",
    "closing_start_s",
    "closing_end_s",
    "closing_hand_speed_mean_m_s",
    "closing_hand_speed_max_m_s",
    "closing_arm_joint_speed_mean_deg_s",
    "closing_arm_joint_speed_max_deg_s",
    "closing_forearm_twist_deg",
    "closing_flexion_start",
    "closing_flexion_end",
    "object_moved_at_grasp_m",
    "lift_onset_s",
    *(f"lift_{j}_deg" for j in LIFT_JOINTS),
    "lift_palm_normal_z_change",
    "peak_clearance_m",
    "peak_clearance_s",
    "hold_table_touch_frac",
    "hold_object_table_frac",
    "hold_clearance_table_m",
    "hold_clearance_table_min_m",
    "hold_clearance_hand_m",
    "hold_palm_normal_z",
    *(f"hold_touch_{p}" for p in TOUCH_PARTS),
    "hold_digits",
    "hold_thumb_opposition_frac",
    "strategy",
)


def write_behaviour_csv(
    path: Union[str, os.PathLike[str]], rows: Sequence[Mapping[str, Any]]
) -> None:
    """``rows`` (of :func:`record_behaviour`) as a CSV of :data:`BEHAVIOUR_COLUMNS`."""
    buffer = io.StringIO(newline="")
    writer = csv.DictWriter(buffer, BEHAVIOUR_COLUMNS, extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _cell(row[k]) for k in BEHAVIOUR_COLUMNS})
    atomic_write_text(Path(path), buffer.getvalue())


def _cell(value: Any) -> Any:
    if isinstance(value, float):
        return "" if np.isnan(value) else f"{value:.6g}"
    return value
