"""Figure 6: one recorded trial's time series (joint angles, hand-object distance, hand
speed, finger flexion, touch and grasp) stacked on one time axis."""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Optional

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

from prehension_rs.trace import hand_speed
from prehension_rs.viz._common import FINGERS, TOUCH_NAMES, PathLike, _save_file, _sensor_group
from prehension_rs.viz.geometry import NEAR_M, _object_note, _palm_link, object_near

#: Characters per line of the figure's title (9 inches wide at the default font size).
_TITLE_CHARS = 95

__all__ = ["plot_time_series"]


def plot_time_series(
    record: Mapping[str, Any],
    out_file: PathLike,
    *,
    title: str,
    score_from_s: Optional[float] = None,
    table_top_z_m: Optional[float] = None,
) -> Path:
    """Joint angles, hand-object distance, hand speed, finger flexion, touch and grasp of
    one recorded trial, stacked on one time axis. If the object left the table
    (``object_near``), a dotted line marks when, and the distance and height scales stop at
    what it did near the table (down to 16 cm below the table top). The hand speed is
    ``behaviour``'s: the palm link origin's."""
    t = np.asarray(record["time_s"])
    names = list(record["link_names"])
    sensors = np.asarray(record["sensors"])
    fig, axes = plt.subplots(6, 1, figsize=(9.0, 12.0), dpi=120, sharex=True)
    _arm_joints_panel(axes[0], t, record, names)
    note, left_s, height = _object_off_table(record, t, table_top_z_m)
    _distance_panel(axes[1], t, record, note, height)
    _hand_speed_panel(axes[2], t, record, names)
    finger_flexion = sensors[:, _sensor_group("hand_proprio")]
    _sensor_panel(axes[3], t, finger_flexion, FINGERS, "finger flexion\n(0 open, 1 closed)")
    _sensor_panel(axes[4], t, sensors[:, _sensor_group("touch")], TOUCH_NAMES, "touch sensor")
    _grasp_panel(axes[5], t, record, note, height)

    for ax in axes:
        ax.grid(True, alpha=0.3)
        if score_from_s is not None:
            ax.axvspan(score_from_s, t[-1], color="0.92", zorder=-1)
    if left_s is not None:
        for ax in (axes[1], axes[5]):
            ax.axvline(left_s, color="0.4", linewidth=0.9, linestyle=":")
    # The title wrapped to the figure's width (a long one was cut at both edges).
    full = title + ("  (shaded: scored steps)" if score_from_s is not None else "")
    axes[0].set_title(textwrap.fill(full, width=_TITLE_CHARS))
    fig.tight_layout()
    return _save_file(fig, out_file)


def _arm_joints_panel(
    ax: Any, t: npt.NDArray[np.float64], record: Mapping[str, Any], names: list[str]
) -> None:
    """The arm's joint angles A..G in degrees."""
    q = np.degrees(np.asarray(record["joint_angles"]))
    cmap = plt.get_cmap("tab10")
    # The record's first seven links are the arm DOFs A..G, in joint-angle order.
    for j, name in enumerate(names[:7]):
        ax.plot(t, q[:, j], color=cmap(j), label=name.replace("_", " "))
    ax.set_ylabel("arm joint (deg)")
    ax.legend(fontsize=7, ncol=1, loc="upper left", bbox_to_anchor=(1.01, 1.0))


def _object_off_table(
    record: Mapping[str, Any], t: npt.NDArray[np.float64], table_top_z_m: Optional[float]
) -> tuple[Optional[str], Optional[float], Optional[npt.NDArray[np.float64]]]:
    """The note on an object that left the table (None if it stayed near it), when it left
    (s) and the object centre's height above the table (cm); all None without a table."""
    # An object knocked off the table falls without end (there is no floor): its distance
    # and height would set the scales, so they stop at what the object did near the table.
    if table_top_z_m is None:
        return None, None, None
    height = 100.0 * (np.asarray(record["object_pose"])[:, 2] - table_top_z_m)
    near = object_near(record, table_top_z_m)
    note = _object_note(record, near, short=True)
    left_s = float(t[np.flatnonzero(~near)[0]]) if note is not None else None
    return note, left_s, height


def _distance_panel(
    ax: Any,
    t: npt.NDArray[np.float64],
    record: Mapping[str, Any],
    note: Optional[str],
    height: Optional[npt.NDArray[np.float64]],
) -> None:
    """The hand-object distance in cm; scaled to the object's time near the table (with
    ``note``) if it left it."""
    distance = 100.0 * np.asarray(record["distance_m"])
    ax.plot(t, distance, color="tab:blue")
    ax.set_ylabel("hand-object\ndistance (cm)")
    ax.set_ylim(bottom=0)
    if height is not None and note is not None:
        shown = np.isfinite(height) & (height >= -100.0 * NEAR_M - 1.0)
        top = float(np.nanmax(distance[shown])) if shown.any() else 5.0
        ax.set_ylim(0.0, max(5.0, 1.1 * top))
        ax.text(
            0.01,
            0.93,
            note,
            transform=ax.transAxes,
            va="top",
            fontsize=7,
            color="0.25",
            bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 1.5},
        )


def _hand_speed_panel(
    ax: Any, t: npt.NDArray[np.float64], record: Mapping[str, Any], names: list[str]
) -> None:
    """The hand's speed, m/s: ``behaviour``'s (the palm link origin's mean speed over each
    step), so the panel's peaks are the ``behaviour`` CSV's."""
    ax.plot(t, hand_speed(record, _palm_link(names)), color="tab:red")
    ax.set_ylabel("hand speed (m/s),\npalm link origin")
    ax.set_ylim(bottom=0)


def _sensor_panel(
    ax: Any,
    t: npt.NDArray[np.float64],
    values: npt.NDArray[np.float64],
    labels: Sequence[str],
    ylabel: str,
) -> None:
    """One line per column of ``values`` (sensor readings in [0, 1]), labelled ``labels``."""
    cmap = plt.get_cmap("tab10")
    for j, name in enumerate(labels):
        ax.plot(t, values[:, j], color=cmap(j), label=name)
    ax.set_ylabel(ylabel)
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))


def _grasp_panel(
    ax: Any,
    t: npt.NDArray[np.float64],
    record: Mapping[str, Any],
    note: Optional[str],
    height: Optional[npt.NDArray[np.float64]],
) -> None:
    """Whether the object is grasped (green), with the object's height above the table on a
    second axis when known; the time axis of the whole figure."""
    grasp = np.asarray(record["grasp"], dtype=float)
    ax.fill_between(t, 0, grasp, step="post", color="tab:green", alpha=0.35, label="grasped")
    ax.set_ylim(-0.05, 1.05)
    ax.set_yticks([0, 1], ["no", "yes"])
    if height is not None:
        twin = ax.twinx()
        twin.plot(t, height, color="0.2", linewidth=1.2)
        finite = height[np.isfinite(height)]
        low = float(finite.min()) if len(finite) else 0.0
        high = float(finite.max()) if len(finite) else 0.0
        # Down to 16 cm below the table top at most: a fallen object goes off the scale.
        low = max(low, -100.0 * NEAR_M - 1.0) if note is not None else low
        twin.set_ylim(min(0.0, low), max(5.0, high + 1.0))
        twin.set_ylabel("object centre above\ntable (cm), black line")
    ax.set_ylabel("grasp (green)")
    ax.set_xlabel("time (s)")
    ax.set_xlim(t[0], t[-1])
