"""Snapshots (Figure 6) and animations of a recorded trial, drawn from its geometry."""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Optional

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # type: ignore[import-untyped]

from prehension_rs._files import atomic_write_staged, make_dir
from prehension_rs.analysis import trial_object
from prehension_rs.viz._common import (
    PathLike,
    _save_file,
)
from prehension_rs.viz.geometry import (
    NEAR_M,
    _clip,
    _hand_distance,
    _limits,
    _object_note,
    _object_points,
    _object_surface,
    _skeleton_points,
    object_near,
    skeleton,
)

#: The hand is in the animation's view while a hand link is this close to the object's
#: centre (m).
WORKSPACE_M = 0.06


def trial_views(
    record: Mapping[str, Any], scene: dict[str, Any], obj: dict[str, Any]
) -> dict[str, tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]]:
    """The (lo, hi) corners of the replay views of a trial: ``"arm"`` frames the robot
    (shoulder to fingertips, over the whole trial) and the table top, ``"hand"`` the hand
    over the trial and the table's height; both add the object while ``object_near`` and
    near the table or hand. ``"workspace"`` (the animation's) frames the object and the
    hand only in the steps it is within ``WORKSPACE_M`` of the object (``"hand"`` if it
    never is), so the grasp fills the view."""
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
    views = {"arm": arm, "hand": (lo, hi), "workspace": (lo.copy(), hi.copy())}
    with np.errstate(invalid="ignore"):
        close = np.flatnonzero(_hand_distance(record) <= WORKSPACE_M)
    if len(close) and len(objects):
        # The hand only while it is at the object: the reach from afar is cut at the edge.
        _, at_object = _skeleton_points(names, poses[close])
        wlo, whi = _limits(np.concatenate([at_object, objects]), 0.01, 0.08)
        wlo[2] = min(wlo[2], table_z - 0.005)
        views["workspace"] = (wlo, whi)
    return views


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
    polygons = _object_surface(obj_pose, obj["shape"], obj["size_m"])
    # The box shows its edges; the round shapes are shaded, their triangles' edges unstroked.
    look: dict[str, Any] = (
        {"edgecolor": "saddlebrown", "linewidth": 0.4}
        if obj["shape"] == "box"
        else {"linewidth": 0, "shade": True}
    )
    surface = Poly3DCollection(
        list(polygons), facecolors=obj["colour"], alpha=0.55 * alpha + 0.2, **look
    )
    ax.add_collection3d(surface)
    artists.append(surface)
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
    record: Mapping[str, Any],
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
    record: Mapping[str, Any],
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


#: Characters per line of the animation's title (9-point text on a 6-inch figure).
_TITLE_CHARS = 78


def animate_trial(
    record: Mapping[str, Any],
    out_file: PathLike,
    *,
    object_kind: str,
    scene: dict[str, Any],
    title: str,
    every: int = 5,
    progress: bool = False,
) -> Path:
    """An animated GIF of the trial, every ``every``-th control step, played in real time,
    in the "workspace" view of ``trial_views`` (the hand at the object), the title wrapped
    to the figure's width; the object is drawn only while ``object_near``."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    names = list(record["link_names"])
    poses = np.asarray(record["link_poses"])
    obj_poses = np.asarray(record["object_pose"])
    t = np.asarray(record["time_s"])
    obj = _object_style(object_kind, scene)
    near = object_near(record, float(scene["table_top_z_m"]))
    frames = list(range(0, len(t), max(every, 1)))
    grasp = np.asarray(record["grasp"])
    fig = plt.figure(figsize=(6.0, 6.0), dpi=90)
    ax = fig.add_subplot(projection="3d")
    _frame_axes(ax, trial_views(record, scene, obj)["workspace"], scene, zoom=1.1)
    ax.view_init(elev=_ELEV, azim=_AZIM)
    artists: list[Any] = []
    # The title wrapped to the figure's width (a long one was cut at both edges), the clock
    # under it, and the axes below both.
    lines = textwrap.wrap(title, width=_TITLE_CHARS) or [""]
    head = 0.012 + 0.034 * len(lines)
    fig.text(0.5, 0.99, "\n".join(lines), ha="center", va="top", fontsize=9)
    text = fig.text(0.03, 0.985 - head, "", va="top", fontsize=10, family="monospace")
    away = fig.text(0.03, 0.015, "", fontsize=8, color="0.3")
    away_from = np.flatnonzero(~near)
    fig.subplots_adjust(left=0.02, right=0.98, top=0.96 - head, bottom=0.05)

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
    fps = max(1, round(1.0 / (dt * max(every, 1))))
    atomic_write_staged(out_file, lambda staged: anim.save(staged, writer=PillowWriter(fps=fps)))
    if bar is not None:
        bar.close()
    plt.close(fig)
    return out_file
