"""Figures of a run: fitness curves (Figure 5), a trial's time series and its snapshots
(Figure 6), an animation of the trial, the position-test heat maps (Figure 7) and the
object-test bars (Figure 9).

Everything is drawn headless with matplotlib's Agg backend from arrays that Rust produced;
no function here simulates anything.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Optional, Union

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # type: ignore[import-untyped]

from prehension_rs._files import make_dir, naming
from prehension_rs._native import HELD_MIN_RUN_STEPS, default_config_toml, model_info
from prehension_rs.analysis import trial_object

__all__ = [
    "FINGERS",
    "animate_trial",
    "object_near",
    "plot_fitness",
    "plot_objects",
    "plot_positions",
    "plot_snapshots",
    "plot_study",
    "plot_time_series",
    "skeleton",
    "snapshot_figure",
    "trial_views",
]

PathLike = Union[str, "os.PathLike[str]"]

#: Touch sensor order (paper): the five digits, then palm + wrist.
TOUCH_NAMES: tuple[str, ...] = ("thumb", "index", "middle", "ring", "pinky", "palm+wrist")
#: Hand proprioceptor order: thumb MP-B, then the PIP of index, middle, ring, pinky.
FINGERS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "pinky")


def _sensor_group(name: str) -> slice:
    """Where sensor group ``name`` (``vision``, ``arm_proprio``, ``hand_proprio``,
    ``touch``) lies in the sensor vector, from the core's layout (``model_info``)."""
    for group in _sensor_layout():
        if group["name"] == name:
            return slice(int(group["offset"]), int(group["offset"]) + int(group["size"]))
    raise KeyError(name)


@functools.lru_cache(maxsize=1)
def _sensor_layout() -> tuple[dict[str, Any], ...]:
    return tuple(model_info(default_config_toml())["sensors"])


def _save(fig: Figure, out: Path, stem: str, formats: Sequence[str]) -> list[Path]:
    make_dir(out)
    written = []
    for ext in formats:
        path = out / f"{stem}.{ext}"
        with naming(path):
            fig.savefig(path)
        written.append(path)
    plt.close(fig)
    return written


def _save_file(fig: Figure, out_file: PathLike) -> Path:
    path = Path(out_file)
    make_dir(path.parent)
    with naming(path):
        fig.savefig(path)
    plt.close(fig)
    return path


# --- Figure 5 -------------------------------------------------------------------------------


def plot_fitness(
    histories: dict[int, dict[str, npt.NDArray[np.float64]]],
    out: PathLike,
    *,
    title: str = "Fitness per generation",
    formats: Sequence[str] = ("png", "svg"),
) -> list[Path]:
    """Best (solid) and mean (dashed) fitness per generation of every replication."""
    fig, ax = plt.subplots(figsize=(8.0, 4.6), dpi=150)
    cmap = plt.get_cmap("tab10")
    for i, (rep, h) in enumerate(sorted(histories.items())):
        colour = cmap(i % 10)
        gen = h.get("generation", np.arange(len(h.get("best", []))))
        ax.plot(gen, h["best"], color=colour, linewidth=1.8, label=f"replication {rep}")
        ax.plot(gen, h["mean"], color=colour, linewidth=1.0, linestyle="--", alpha=0.75)
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness F (eq. 3)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    handles, labels = ax.get_legend_handles_labels()
    handles += [
        Line2D([], [], color="0.3", linewidth=1.8),
        Line2D([], [], color="0.3", linewidth=1.0, linestyle="--"),
    ]
    labels += ["best of generation", "population mean"]
    ax.legend(handles, labels, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    return _save(fig, Path(out), "fitness", formats)


def plot_study(
    histories: dict[str, dict[int, dict[str, npt.NDArray[np.float64]]]],
    out: PathLike,
    *,
    title: str = "Controlled runs",
    formats: Sequence[str] = ("png", "svg"),
) -> list[Path]:
    """A study's conditions side by side: the best fitness per generation (under each
    condition's own rule) and the held trials of the best genome, one colour per condition,
    one line per seed."""
    fig, (ax_f, ax_h) = plt.subplots(1, 2, figsize=(11.0, 4.2), dpi=150)
    cmap = plt.get_cmap("tab10")
    for i, (name, reps) in enumerate(histories.items()):
        colour = cmap(i % 10)
        for j, (_, h) in enumerate(sorted(reps.items())):
            gen = h.get("generation", np.arange(len(h.get("best", []))))
            label = name if j == 0 else None
            ax_f.plot(gen, h["best"], color=colour, linewidth=1.2, alpha=0.85, label=label)
            if "best_held_trials" in h:
                # Seeds offset a little so that equal counts stay visible.
                held = h["best_held_trials"] + 0.06 * (j - 1)
                ax_h.step(gen, held, where="post", color=colour, linewidth=1.2, alpha=0.85)
    ax_f.set_ylabel("best fitness F (own rule)")
    ax_h.set_ylabel("held trials of the best genome")
    for ax in (ax_f, ax_h):
        ax.set_xlabel("generation")
        ax.grid(True, alpha=0.3)
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
        ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    ax_h.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    ax_f.legend(fontsize=8, loc="upper left")
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, Path(out), "study", formats)


# --- Figure 6: time series --------------------------------------------------------------------


def plot_time_series(
    record: dict[str, Any],
    out_file: PathLike,
    *,
    title: str,
    score_from_s: Optional[float] = None,
    table_top_z_m: Optional[float] = None,
) -> Path:
    """Joint angles, hand-object distance, hand speed, finger flexion, touch and grasp of
    one recorded trial, stacked on one time axis. If the object left the table
    (``object_near``), a dotted line marks when, and the distance and height scales stop at
    what it did near the table (down to 16 cm below the table top). The hand speed is that
    of the mean position of the hand's links."""
    t = np.asarray(record["time_s"])
    q = np.degrees(np.asarray(record["joint_angles"]))
    names = list(record["link_names"])
    sensors = np.asarray(record["sensors"])
    hand = np.asarray(record["link_poses"])[:, _hand_links(names), :3].mean(axis=1)
    speed = np.linalg.norm(np.gradient(hand, t, axis=0), axis=1)
    fig, axes = plt.subplots(6, 1, figsize=(9.0, 12.0), dpi=120, sharex=True)
    cmap = plt.get_cmap("tab10")

    ax = axes[0]
    # The record's first seven links are the arm DOFs A..G, in joint-angle order.
    for j, name in enumerate(names[:7]):
        ax.plot(t, q[:, j], color=cmap(j), label=name.replace("_", " "))
    ax.set_ylabel("arm joint (deg)")
    ax.legend(fontsize=7, ncol=1, loc="upper left", bbox_to_anchor=(1.01, 1.0))

    # An object knocked off the table falls without end (there is no floor): its distance
    # and height would set the scales, so they stop at what the object did near the table.
    note, left_s, height = None, None, None
    if table_top_z_m is not None:
        height = 100.0 * (np.asarray(record["object_pose"])[:, 2] - table_top_z_m)
        near = object_near(record, table_top_z_m)
        note = _object_note(record, near, short=True)
        left_s = float(t[np.flatnonzero(~near)[0]]) if note is not None else None

    ax = axes[1]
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

    ax = axes[2]
    ax.plot(t, speed, color="tab:red")
    ax.set_ylabel("hand speed (m/s)")
    ax.set_ylim(bottom=0)

    ax = axes[3]
    for j, name in enumerate(FINGERS):
        ax.plot(t, sensors[:, _sensor_group("hand_proprio")][:, j], color=cmap(j), label=name)
    ax.set_ylabel("finger flexion\n(0 open, 1 closed)")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))

    ax = axes[4]
    for j, name in enumerate(TOUCH_NAMES):
        ax.plot(t, sensors[:, _sensor_group("touch")][:, j], color=cmap(j), label=name)
    ax.set_ylabel("touch sensor")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))

    ax = axes[5]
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

    for ax in axes:
        ax.grid(True, alpha=0.3)
        if score_from_s is not None:
            ax.axvspan(score_from_s, t[-1], color="0.92", zorder=-1)
    if left_s is not None:
        for ax in (axes[1], axes[5]):
            ax.axvline(left_s, color="0.4", linewidth=0.9, linestyle=":")
    axes[0].set_title(title + ("  (shaded: scored steps)" if score_from_s is not None else ""))
    fig.tight_layout()
    return _save_file(fig, out_file)


# --- Figure 6: 3-D skeleton -------------------------------------------------------------------


def _rotate(q: npt.NDArray[np.float64], v: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Rotate v by the unit quaternion q = (x, y, z, w)."""
    u, w = q[:3], q[3]
    return np.asarray(
        2.0 * np.dot(u, v) * u + (w * w - np.dot(u, u)) * v + 2.0 * w * np.cross(u, v)
    )


#: Line widths (points) of the arm's and the hand's segments in ``skeleton``.
_ARM_WIDTH, _HAND_WIDTH = 7.0, 3.0


def skeleton(
    names: Sequence[str], poses: npt.NDArray[np.float64]
) -> tuple[list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float]], Any]:
    """Segments (start, end, width) of the arm and hand at one step, and the palm polygon.

    ``poses`` is (n_links, 7), the body frames of ``record["link_poses"]``; each link is drawn
    from its parent's origin to its own, a fingertip as a short extension of the last one.
    """
    idx = {n: i for i, n in enumerate(names)}
    p = poses[:, :3]
    segs: list[tuple[Any, Any, float]] = []
    arm = list(range(min(7, len(names))))  # the arm DOFs A..G come first
    for a, b in zip(arm, arm[1:]):
        if np.linalg.norm(p[b] - p[a]) > 1e-6:
            segs.append((p[a], p[b], _ARM_WIDTH))
    wrist = p[idx["wrist_abduction"]] if "wrist_abduction" in idx else p[arm[-1]]
    chains = [
        [f"{f}_{j}" for j in ("mp_abduction", "mp_flexion", "pip_flexion", "dip_flexion")]
        for f in ("index", "middle", "ring", "pinky")
    ]
    chains.append(
        ["thumb_mpa_abduction", "thumb_mpa_supination", "thumb_mpb_flexion", "thumb_pip_flexion"]
    )
    for chain in chains:
        pts = [wrist] if chain[0].startswith("thumb") else []
        for name in chain:
            if name in idx and (not pts or np.linalg.norm(p[idx[name]] - pts[-1]) > 1e-6):
                pts.append(p[idx[name]])
        if len(pts) >= 2:
            pts.append(pts[-1] + 0.8 * (pts[-1] - pts[-2]))
        for a, b in zip(pts, pts[1:]):
            segs.append((a, b, _HAND_WIDTH))
    palm = None
    knuckles = [f"{f}_mp_abduction" for f in ("index", "pinky")]
    if all(k in idx for k in knuckles):
        ik, pk = p[idx[knuckles[0]]], p[idx[knuckles[1]]]
        half = 0.5 * (ik - pk)
        palm = np.array([wrist + half, ik, pk, wrist - half])
    return segs, palm


def _clip(a: Any, b: Any, lo: Any, hi: Any) -> Optional[tuple[Any, Any]]:
    """The part of segment a-b inside the box [lo, hi] (Liang-Barsky), or None."""
    d = b - a
    t0, t1 = 0.0, 1.0
    for k in range(3):
        if abs(d[k]) < 1e-15:
            if not lo[k] <= a[k] <= hi[k]:
                return None
            continue
        ta, tb = sorted(((lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]))
        t0, t1 = max(t0, ta), min(t1, tb)
        if t0 > t1:
            return None
    return a + t0 * d, a + t1 * d


def _revolved(profile: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """A surface of revolution about the local y axis: ``profile`` is (n, 2) of (distance
    from the axis, position along it); returns the (n, around, 3) grid."""
    u = np.linspace(0, 2 * np.pi, 25)
    rho, along = profile[:, :1], profile[:, 1:]
    return np.stack(
        [rho * np.cos(u), np.broadcast_to(along, (len(profile), len(u))), rho * np.sin(u)],
        axis=-1,
    )


def _arc(radius: float, centre: float, a0: float, a1: float, n: int) -> npt.NDArray[np.float64]:
    a = np.linspace(a0, a1, n)
    return np.stack([radius * np.cos(a), centre + radius * np.sin(a)], axis=-1)


def _object_local(shape: str, size: Sequence[float]) -> Any:
    """The object's surface in its body's frame, as the simulation builds it: a (n, m, 3)
    grid, or for a box a (6, 4, 3) array of faces. Cylinders and capsules lie along the
    body's y axis, as Rapier's do (the cylinder's body starts turned 90 degrees about x, so
    that it stands on the table; the capsule lies along the world's y)."""
    if shape == "cylinder":
        r, h = size[0], size[1]
        rim = np.linspace(0.0, r, 4)
        side = np.linspace(-h / 2, h / 2, 6)
        profile = np.concatenate(
            [
                np.stack([rim, np.full_like(rim, -h / 2)], axis=-1),
                np.stack([np.full_like(side, r), side], axis=-1),
                np.stack([rim[::-1], np.full_like(rim, h / 2)], axis=-1),
            ]
        )
        return _revolved(profile)
    if shape == "capsule":
        r, half = size[0], size[1] / 2 - size[0]
        profile = np.concatenate(
            [_arc(r, -half, -np.pi / 2, 0.0, 7), _arc(r, half, 0.0, np.pi / 2, 7)]
        )
        return _revolved(profile)
    if shape == "box":
        hx, hy, hz = (0.5 * float(v) for v in size[:3])
        c = np.array(
            [[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
        )
        faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
        return c[np.array(faces)]
    unit = _revolved(_arc(1.0, 0.0, -np.pi / 2, np.pi / 2, 13))
    radii = np.array(size[:3] if shape == "ellipsoid" else [size[0]] * 3, dtype=float)
    return unit * radii


def _object_surface(pose: npt.NDArray[np.float64], shape: str, size: Sequence[float]) -> Any:
    """The object's surface (see _object_local) moved to ``pose`` (x y z qx qy qz qw)."""
    local = _object_local(shape, size)
    flat = local.reshape(-1, 3)
    world = np.array([_rotate(pose[3:], v) for v in flat]) + pose[:3]
    return world.reshape(local.shape)


#: An object is drawn, and framed, only while its centre is within this distance of the
#: table top's height or of the hand: one knocked off the table falls without end (there is
#: no floor), and framing it would shrink the robot to a speck.
NEAR_M = 0.15


def _hand_links(names: Sequence[str]) -> slice:
    """The links from the wrist onwards: the hand."""
    return slice(list(names).index("wrist_abduction") if "wrist_abduction" in names else 6, None)


def _hand_distance(record: dict[str, Any]) -> npt.NDArray[np.float64]:
    """(T,) distance from the object's centre to the nearest hand link origin."""
    centre = np.asarray(record["object_pose"])[:, :3]
    hand = np.asarray(record["link_poses"])[:, _hand_links(record["link_names"]), :3]
    return np.asarray(np.linalg.norm(hand - centre[:, None, :], axis=-1).min(axis=1))


def object_near(
    record: dict[str, Any], table_top_z_m: float, within_m: float = NEAR_M
) -> npt.NDArray[np.bool_]:
    """(T,) whether the object's centre is within ``within_m`` of the table top's height or
    of a hand link, step by step: the steps at which replays draw the object (the first
    other step is when it "left the table")."""
    centre = np.asarray(record["object_pose"])[:, :3]
    with np.errstate(invalid="ignore"):
        near = (np.abs(centre[:, 2] - table_top_z_m) <= within_m) | (
            _hand_distance(record) <= within_m
        )
    return np.asarray(near & np.isfinite(centre).all(axis=1))


def _object_note(
    record: dict[str, Any], near: npt.NDArray[np.bool_], *, short: bool = False
) -> Optional[str]:
    """A line saying when the object left the table and hand (``object_near``), or None if
    it never did; ``short`` leaves out that it is drawn only while near."""
    away = np.flatnonzero(~near)
    if not len(away):
        return None
    t = np.asarray(record["time_s"])
    z_end = float(np.asarray(record["object_pose"])[-1, 2])
    where = f"z = {z_end:.2f} m at the end" if np.isfinite(z_end) else "non-finite at the end"
    note = f"object left the table at t = {t[away[0]]:.2f} s ({where})"
    if short:
        return note + "; its curves run off the scale"
    return note + f"; drawn only within {100 * NEAR_M:.0f} cm of the table top or hand"


def _skeleton_points(
    names: Sequence[str], poses: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(N, 3) every segment end and palm corner that ``skeleton`` draws over the steps of
    ``poses`` (T, n_links, 7): of the arm and hand, and of the hand only."""
    arm: list[Any] = []
    hand: list[Any] = []
    for step in poses:
        segs, palm = skeleton(names, step)
        for a, b, w in segs:
            (arm if w >= _ARM_WIDTH else hand).extend((a, b))
        if palm is not None:
            hand.extend(palm)
    hand_pts = np.asarray(hand, dtype=float).reshape(-1, 3)
    return np.concatenate([np.asarray(arm, dtype=float).reshape(-1, 3), hand_pts]), hand_pts


def _object_points(
    obj_poses: npt.NDArray[np.float64], near: npt.NDArray[np.bool_], obj: dict[str, Any]
) -> npt.NDArray[np.float64]:
    """The corners of a box around the object at every step that it is drawn."""
    radius = float(np.linalg.norm(_object_local(obj["shape"], obj["size_m"]), axis=-1).max())
    centres = obj_poses[near, :3]
    return np.concatenate([centres - radius, centres + radius]).reshape(-1, 3)


def _limits(
    points: npt.NDArray[np.float64], margin: float, min_span: float
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The box around the finite ``points``, ``margin`` wider on each side and at least
    ``min_span`` along each axis."""
    points = points[np.isfinite(points).all(axis=1)]
    if not len(points):  # a diverged trial: any box, the drawing is cut to it
        points = np.zeros((1, 3))
    lo, hi = points.min(axis=0) - margin, points.max(axis=0) + margin
    grow = 0.5 * np.maximum(min_span - (hi - lo), 0.0)
    return lo - grow, hi + grow


def trial_views(
    record: dict[str, Any], scene: dict[str, Any], obj: dict[str, Any]
) -> dict[str, tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]]:
    """The (lo, hi) corners of the replay views of a trial: ``"arm"`` frames the robot
    (shoulder to fingertips, over the whole trial) and the table top, ``"hand"`` the hand
    over the trial and the table's height; both add the object while ``object_near`` and
    near the table or hand."""
    names = list(record["link_names"])
    poses = np.asarray(record["link_poses"])
    obj_poses = np.asarray(record["object_pose"])
    table_z = float(scene["table_top_z_m"])
    (cx, cy), (hx, hy) = scene["table_centre_xy_m"], scene["table_half_extents_m"]
    # The object while it is drawn, and over the table (give or take NEAR_M) or at the hand:
    # not flying far out at the table's height (it is drawn then only if it is in view).
    beside = np.hypot(
        np.maximum(np.abs(obj_poses[:, 0] - cx) - hx, 0.0),
        np.maximum(np.abs(obj_poses[:, 1] - cy) - hy, 0.0),
    )
    with np.errstate(invalid="ignore"):
        framed = object_near(record, table_z) & (
            (beside <= NEAR_M) | (_hand_distance(record) <= NEAR_M)
        )
    objects = _object_points(obj_poses, framed, obj)
    table = np.array(
        [[cx + sx * hx, cy + sy * hy, table_z] for sx in (-1, 1) for sy in (-1, 1)], dtype=float
    )
    robot, hand = _skeleton_points(names, poses)
    arm = _limits(np.concatenate([robot, table, objects]), 0.03, 0.2)
    lo, hi = _limits(np.concatenate([hand, objects]), 0.02, 0.12)
    lo[2] = min(lo[2], table_z - 0.01)  # the table top in view, as the reference
    return {"arm": arm, "hand": (lo, hi)}


def _nice_step(span: float, ticks: int) -> float:
    """A 1, 2 or 5 times a power of ten tick step giving about ``ticks`` ticks on ``span``."""
    raw = span / max(ticks, 1)
    power = 10.0 ** np.floor(np.log10(raw))
    return float(power * min(m for m in (1.0, 2.0, 5.0, 10.0) if m * power >= raw))


def _frame_axes(
    ax: Any,
    limits: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
    scene: dict[str, Any],
    *,
    ticks: int = 8,
    zoom: float = 1.05,
) -> None:
    """Set the view box ``limits`` at one scale on all three axes (equal aspect, the same
    tick step on each), the axis labels, and the table top cut to the view. ``zoom`` is
    for a box no taller than it is wide; a taller one is drawn smaller, to leave room for
    the tick labels below it."""
    lo, hi = limits
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    span = hi - lo
    tall = span[2] > max(span[0], span[1])
    ax.set_box_aspect(tuple(span), zoom=zoom * (0.9 if tall else 1.0))
    ax.set_proj_type("ortho")
    step = _nice_step(float(np.max(hi - lo)), ticks)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(matplotlib.ticker.MultipleLocator(step))
    ax.set_xlabel("x forward (m)", fontsize=8, labelpad=2)
    ax.set_ylabel("y left (m)", fontsize=8, labelpad=2)
    ax.set_zlabel("z up (m)", fontsize=8, labelpad=2)
    ax.tick_params(labelsize=6, pad=0)
    # The table top (its real extent, cut to the view) as a translucent plane.
    table_z = float(scene["table_top_z_m"])
    (cx, cy), (hx, hy) = scene["table_centre_xy_m"], scene["table_half_extents_m"]
    x0, x1 = max(cx - hx, lo[0]), min(cx + hx, hi[0])
    y0, y1 = max(cy - hy, lo[1]), min(cy + hy, hi[1])
    if x0 < x1 and y0 < y1 and lo[2] <= table_z <= hi[2]:
        table = Poly3DCollection(
            [[(x0, y0, table_z), (x1, y0, table_z), (x1, y1, table_z), (x0, y1, table_z)]],
            facecolor="burlywood",
            edgecolor="saddlebrown",
            linewidth=0.6,
            alpha=0.35,
        )
        ax.add_collection3d(table)


def _draw_frame(
    ax: Any,
    names: Sequence[str],
    poses: npt.NDArray[np.float64],
    obj_pose: Optional[npt.NDArray[np.float64]],
    obj: dict[str, Any],
    colour: Any,
    alpha: float,
) -> list[Any]:
    """Draw the arm and hand at one step, cut to the axes' box, and the object if
    ``obj_pose`` is given and its centre is in the box."""
    artists: list[Any] = []
    segs, palm = skeleton(names, poses)
    lo = np.array([ax.get_xlim()[0], ax.get_ylim()[0], ax.get_zlim()[0]])
    hi = np.array([ax.get_xlim()[1], ax.get_ylim()[1], ax.get_zlim()[1]])
    for a, b, width in segs:
        clipped = _clip(a, b, lo, hi)
        if clipped is None:
            continue
        a, b = clipped
        (line,) = ax.plot(
            [a[0], b[0]],
            [a[1], b[1]],
            [a[2], b[2]],
            color=colour,
            linewidth=width,
            alpha=alpha,
            solid_capstyle="round",
        )
        artists.append(line)
    if palm is not None and np.all((palm >= lo) & (palm <= hi)):
        poly = Poly3DCollection([palm], facecolor=colour, edgecolor=colour, alpha=0.5 * alpha)
        ax.add_collection3d(poly)
        artists.append(poly)
    if obj_pose is None or not np.all((obj_pose[:3] >= lo) & (obj_pose[:3] <= hi)):
        return artists
    surface = _object_surface(obj_pose, obj["shape"], obj["size_m"])
    if obj["shape"] == "box":
        box = Poly3DCollection(
            list(surface),
            facecolor=obj["colour"],
            edgecolor="saddlebrown",
            linewidth=0.4,
            alpha=0.55 * alpha + 0.2,
        )
        ax.add_collection3d(box)
        artists.append(box)
    else:
        artists.append(
            ax.plot_surface(
                surface[..., 0],
                surface[..., 1],
                surface[..., 2],
                color=obj["colour"],
                alpha=0.55 * alpha + 0.2,
                linewidth=0,
                shade=True,
            )
        )
    return artists


#: The camera of the 3-D views: above the robot's right side and a little behind it, so that
#: the hand reaching forward and the object before it are side by side, not one behind the
#: other; looking along parallel rays (orthographic: lengths at one scale, as the axes are).
_ELEV, _AZIM = 25.0, -110.0


def _object_style(kind: str, scene: dict[str, Any]) -> dict[str, Any]:
    """How to draw the trial's object (``analysis.trial_object``: the scene's ``test_object``
    if it has one, else ``kind``)."""
    return {**trial_object(scene, kind), "colour": "tab:orange"}


def snapshot_figure(
    record: dict[str, Any],
    *,
    object_kind: str,
    scene: dict[str, Any],
    title: str,
    n: int = 5,
) -> Figure:
    """The figure of ``plot_snapshots``, not saved: its two 3-D axes are ``fig.axes[:2]``,
    framed by ``trial_views``."""
    names = list(record["link_names"])
    poses = np.asarray(record["link_poses"])
    obj_poses = np.asarray(record["object_pose"])
    t = np.asarray(record["time_s"])
    steps = np.linspace(0, len(t) - 1, n).round().astype(int)
    obj = _object_style(object_kind, scene)
    near = object_near(record, float(scene["table_top_z_m"]))
    views = trial_views(record, scene, obj)
    colours = plt.get_cmap("viridis")(np.linspace(0.85, 0.0, n))
    fig = plt.figure(figsize=(12.0, 6.0), dpi=130)
    for k, (label, view) in enumerate((("whole arm", "arm"), ("hand and object", "hand"))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        _frame_axes(ax, views[view], scene)
        for i, s in enumerate(steps):
            shown = obj_poses[s] if near[s] else None
            alpha = 0.35 + 0.65 * i / (n - 1 or 1)
            _draw_frame(ax, names, poses[s], shown, obj, colours[i], alpha)
        ax.view_init(elev=_ELEV, azim=_AZIM)
        ax.set_title(label, fontsize=10)
    handles = [
        Line2D(
            [],
            [],
            color=colours[i],
            linewidth=4,
            label=f"t = {t[s]:.2f} s" + ("" if near[s] else " (object not shown)"),
        )
        for i, s in enumerate(steps)
    ]
    fig.legend(handles=handles, loc="lower center", ncol=n, fontsize=9, frameon=False)
    note = _object_note(record, near)
    if note is not None:
        fig.text(0.5, 0.945, note, ha="center", va="top", fontsize=8, color="0.3")
    fig.suptitle(title, fontsize=11, y=0.99)
    fig.subplots_adjust(left=0.0, right=1.0, top=0.88, bottom=0.08, wspace=0.05)
    return fig


def plot_snapshots(
    record: dict[str, Any],
    out_file: PathLike,
    *,
    object_kind: str,
    scene: dict[str, Any],
    title: str,
    n: int = 5,
) -> Path:
    """Five superimposed snapshots of arm, hand and object, early (light) to late (dark):
    the whole arm on the left, a close-up of the hand and object on the right. The object
    is drawn only while ``object_near`` (a note gives the time it left the table)."""
    fig = snapshot_figure(record, object_kind=object_kind, scene=scene, title=title, n=n)
    return _save_file(fig, out_file)


def animate_trial(
    record: dict[str, Any],
    out_file: PathLike,
    *,
    object_kind: str,
    scene: dict[str, Any],
    title: str,
    every: int = 5,
    progress: bool = False,
) -> Path:
    """An animated GIF of the trial, every ``every``-th control step, played in real time,
    in the "hand" view of ``trial_views``; the object is drawn only while ``object_near``."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    names = list(record["link_names"])
    poses = np.asarray(record["link_poses"])
    obj_poses = np.asarray(record["object_pose"])
    t = np.asarray(record["time_s"])
    obj = _object_style(object_kind, scene)
    near = object_near(record, float(scene["table_top_z_m"]))
    frames = list(range(0, len(t), max(every, 1)))
    grasp = np.asarray(record["grasp"])
    fig = plt.figure(figsize=(6.0, 5.6), dpi=90)
    ax = fig.add_subplot(projection="3d")
    _frame_axes(ax, trial_views(record, scene, obj)["hand"], scene, zoom=0.95)
    ax.view_init(elev=_ELEV, azim=_AZIM)
    artists: list[Any] = []
    text = fig.text(0.02, 0.95, "", fontsize=10, family="monospace")
    away = fig.text(0.02, 0.02, "", fontsize=8, color="0.3")
    away_from = np.flatnonzero(~near)
    fig.suptitle(title, fontsize=10, x=0.55, y=0.99)
    fig.subplots_adjust(left=0.0, right=1.0, top=0.93, bottom=0.05)

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(frames), desc="animation", unit="frame", dynamic_ncols=True)

    def update(s: int) -> list[Any]:
        for a in artists:
            a.remove()
        artists.clear()
        shown = obj_poses[s] if near[s] else None
        artists.extend(_draw_frame(ax, names, poses[s], shown, obj, "tab:blue", 1.0))
        text.set_text(f"t = {t[s]:4.2f} s" + ("   GRASP" if grasp[s] else ""))
        if len(away_from) and s >= away_from[0]:
            away.set_text(
                f"object left the table at t = {t[away_from[0]]:.2f} s"
                + ("" if near[s] else f", now at z = {obj_poses[s, 2]:.2f} m (not shown)")
            )
        else:
            away.set_text("")
        if bar is not None:
            bar.update(1)
        return artists

    dt = float(t[1] - t[0]) if len(t) > 1 else 0.01
    anim = FuncAnimation(fig, update, frames=frames, init_func=lambda: [], blit=False)
    out_file = Path(out_file)
    make_dir(out_file.parent)
    with naming(out_file):
        anim.save(out_file, writer=PillowWriter(fps=max(1, round(1.0 / (dt * max(every, 1))))))
    if bar is not None:
        bar.close()
    plt.close(fig)
    return out_file


# --- Figure 7 -------------------------------------------------------------------------------


def plot_positions(
    rows: list[dict[str, Any]],
    xs: npt.NDArray[np.float64],
    ys: npt.NDArray[np.float64],
    out_file: PathLike,
    *,
    title: str,
    values: Sequence[tuple[str, str]] = (
        ("grasp_rate", "fraction of trials with a grasp"),
        ("held_rate", "fraction of trials that held the object"),
    ),
) -> Path:
    """Per object, one heat map of each (column, label) of ``values`` (default: the grasp
    rate above the held rate): the column over the grid, left/right across and near/far up,
    seen from above as the robot sees the table (its right on the right)."""
    objects = list(dict.fromkeys(r["object"] for r in rows))
    fig, axes = plt.subplots(
        len(values),
        len(objects),
        figsize=(3.6 * len(objects) + 1.6, 4.4 * len(values)),
        dpi=130,
        layout="constrained",
        squeeze=False,
    )
    for row_axes, (value, label) in zip(axes, values):
        _position_maps(row_axes, rows, objects, xs, ys, value, label)
    fig.supylabel("x (cm): near  <->  far", fontsize=10)
    fig.suptitle(title, fontsize=11)
    return _save_file(fig, out_file)


def _position_maps(
    axes: Any,
    rows: list[dict[str, Any]],
    objects: Sequence[str],
    xs: npt.NDArray[np.float64],
    ys: npt.NDArray[np.float64],
    value: str,
    label: str,
) -> None:
    """One row of ``plot_positions``: a heat map of ``value`` per object, one colour bar."""
    fig = axes[0].figure
    hi = max(1e-12, max(float(r[value]) for r in rows))
    vmax = 1.0 if value in ("grasp_rate", "held_rate", "mean_grasp_fraction") else hi
    dx = (xs[1] - xs[0]) if len(xs) > 1 else 0.01
    dy = (ys[1] - ys[0]) if len(ys) > 1 else 0.01
    # Columns: y from left (+y) to right (-y); rows: x from near (bottom) to far (top).
    extent = (
        100 * (ys[-1] + dy / 2),
        100 * (ys[0] - dy / 2),
        100 * (xs[0] - dx / 2),
        100 * (xs[-1] + dx / 2),
    )
    image = None
    for ax, obj in zip(axes, objects):
        grid = np.full((len(xs), len(ys)), np.nan)
        for r in rows:
            if r["object"] == obj:
                grid[int(r["ix"]), int(r["iy"])] = float(r[value])
        image = ax.imshow(
            grid[:, ::-1],
            origin="lower",
            extent=extent,
            cmap="viridis",
            vmin=0.0,
            vmax=vmax,
            aspect="equal",
            interpolation="nearest",
        )
        for r in rows:
            if r["object"] == obj:
                v = float(r[value])
                ax.text(
                    100 * r["y_m"],
                    100 * r["x_m"],
                    f"{v:.2f}" if vmax <= 1 else f"{v:.0f}",
                    ha="center",
                    va="center",
                    fontsize=6,
                    color="white" if v < 0.6 * vmax else "black",
                )
        ax.set_title(f"{obj}: {value.replace('_', ' ')}")
        ax.set_xlabel("y (cm): robot's left  <->  right")
    assert image is not None
    fig.colorbar(image, ax=list(axes), label=label, shrink=0.8)


# --- Figure 9 -------------------------------------------------------------------------------

#: Bar colours of the object test (Okabe-Ito blue, bluish green and orange: distinct for
#: colour-blind eyes).
_GRASP_COLOUR, _HELD_COLOUR, _FITNESS_COLOUR = "#0072B2", "#009E73", "#E69F00"


def _size_label(shape: str, size: Sequence[float]) -> str:
    """An object's sizes in cm, as a short tick label line."""
    cm = [f"{100.0 * float(v):.3g}" for v in size]
    if shape == "sphere":
        return f"r {cm[0]} cm"
    if shape == "cylinder":
        return f"r {cm[0]}, h {cm[1]} cm"
    if shape == "capsule":
        return f"r {cm[0]}, l {cm[1]} cm"
    if shape == "ellipsoid":
        return "r " + " x ".join(cm) + " cm"
    return " x ".join(cm) + " cm"


def plot_objects(
    rows: list[dict[str, Any]],
    out: PathLike,
    stem: str,
    *,
    title: str,
    formats: Sequence[str] = ("png", "svg"),
) -> list[Path]:
    """Per object, the grasp rate (fraction of its trials with a grasp), the held rate
    (fraction of its trials that held the object: at least ``HELD_MIN_RUN_STEPS``
    consecutive grasp steps and grasped at the end) and the fitness F (eq. 3) over its
    trials, as grouped bars; the ``training`` group's objects (the sphere and cylinder of
    evolution), if any, come first on a grey ground as the reference.

    ``rows`` are object-test rows (``analysis.OBJECT_COLUMNS``, as ``analysis.object_test``
    returns them). An object's F is its trials' mean share times the trials of its condition,
    so a test object's F is the genome's F with that object in every trial.
    """
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in sorted(rows, key=lambda r: r["group"] != "training"):
        groups.setdefault((str(r["group"]), str(r["object"])), []).append(r)
    trials = {
        g: len({int(r["trial"]) for r in rows if r["group"] == g}) for g in {k[0] for k in groups}
    }
    labels, grasp, held, fitness = [], [], [], []
    for (group, name), members in groups.items():
        size = members[0]["size_m"]
        labels.append(
            f"{name}\n{_size_label(str(members[0]['shape']), size)}"
            + ("\n(evolved with)" if group == "training" else "")
        )
        grasp.append(float(np.mean([bool(r["grasped"]) for r in members])))
        held.append(float(np.mean([bool(r["held"]) for r in members])))
        fitness.append(trials[group] * float(np.mean([float(r["fitness"]) for r in members])))
    x = np.arange(len(labels))
    width = 0.27
    fig, ax = plt.subplots(figsize=(1.2 * len(labels) + 1.6, 5.0), dpi=150, layout="constrained")
    n_training = sum(1 for group, _ in groups if group == "training")
    if n_training:
        ax.axvspan(-0.5, n_training - 0.5, color="0.9", zorder=0)
        ax.axvline(n_training - 0.5, color="0.5", linewidth=0.8, linestyle="--", zorder=1)
    bars = [
        ax.bar(
            x - width,
            grasp,
            width,
            color=_GRASP_COLOUR,
            zorder=2,
            label="grasp rate: fraction of trials with a grasp",
        ),
        ax.bar(
            x,
            held,
            width,
            color=_HELD_COLOUR,
            zorder=2,
            label=f"held rate: >= {HELD_MIN_RUN_STEPS} grasp steps in a row, grasped at the end",
        ),
        ax.bar(
            x + width,
            fitness,
            width,
            color=_FITNESS_COLOUR,
            zorder=2,
            label="fitness F (eq. 3) over the object's trials",
        ),
    ]
    for container in bars:
        ax.bar_label(container, fmt="%.2f", fontsize=7, padding=1.5)
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_xlim(-0.5, len(labels) - 0.5)
    ax.set_ylim(0.0, 1.12)
    ax.set_ylabel("grasp rate, held rate, fitness F (all 0..1)")
    ax.set_xlabel("object (sizes: r radius or radii x y z, h height, l total length)")
    ax.grid(True, axis="y", alpha=0.3, zorder=0)
    ax.legend(
        fontsize=8,
        loc="lower center",
        bbox_to_anchor=(0.5, 1.0),
        ncols=3 if len(labels) >= 6 else 1,
        frameon=False,
    )
    fig.suptitle(title, fontsize=10)
    return _save(fig, Path(out), stem, formats)
