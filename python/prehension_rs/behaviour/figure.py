"""The behaviour of every trial in one figure: the hand speed with the three phases beside
the arrival speeds, the forearm twist, the object's clearance and the hold's contacts."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Union

import numpy as np

from prehension_rs.behaviour.definitions import DECELERATED_BELOW, TOUCH_PARTS

__all__ = ["plot_behaviour"]

_PHASE_COLOURS = ("#fde0c5", "#d5e8d4", "#dae8fc")
_PHASE_NAMES = ("1 reach", "2 close", "3 lift + hold")
#: The line colour of each object, gray for any other.
_OBJECT_COLOURS = {"sphere": "tab:blue", "cylinder": "tab:orange"}
#: The reach panel's time span, s.
_REACH_S = 0.6
#: The clearance panel's lower limit, cm: an object whose bottom is lower than this has
#: left the table over its edge; its fall is clipped (and counted in the title) so that
#: the held objects' few centimetres stay readable.
_FELL_BELOW_CM = -3.0

Rows = Sequence[Mapping[str, Any]]


def plot_behaviour(
    rows: Rows,
    out: Union[str, os.PathLike[str]],
    stem: str,
    *,
    title: str,
    score_from_s: float,
    formats: Sequence[str] = ("png", "svg"),
) -> list[Any]:
    """The behaviour of every trial in one figure: the hand speed profiles overlaid with the
    three phases (full trial, log scale; and the reach, linear), and beside them the arrival
    speed at the first contact per trial, the forearm twist and palm normal, the object's
    clearance above the table, and which parts touch the object and the table over the
    scored steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from prehension_rs.viz._common import _save

    fig = plt.figure(figsize=(15.0, 8.6), dpi=130, layout="constrained")
    grid = fig.add_gridspec(2, 3, width_ratios=(1.35, 1.0, 1.0))
    ax_speed = fig.add_subplot(grid[0, 0])
    ax_reach = fig.add_subplot(grid[1, 0])
    ax_arrive = fig.add_subplot(grid[0, 1])
    ax_twist = fig.add_subplot(grid[0, 2])
    ax_clear = fig.add_subplot(grid[1, 1])
    ax_touch = fig.add_subplot(grid[1, 2])
    t_end = max(float(r["series"]["time_s"][-1]) for r in rows)
    bounds = _phase_bounds(rows, t_end)
    for ax in (ax_speed, ax_twist, ax_clear):
        _shade_phases(ax, bounds)
    _speed_panel(ax_speed, rows, t_end, score_from_s)
    _reach_panel(ax_reach, rows)
    _arrival_panel(ax_arrive, rows)
    _twist_panel(ax_twist, rows, t_end)
    _clearance_panel(ax_clear, rows, t_end)
    _touch_panel(fig, ax_touch, rows)
    fig.suptitle(title, fontsize=11)
    return _save(fig, Path(out), stem, formats)


def _colour(row: Mapping[str, Any]) -> str:
    return _OBJECT_COLOURS.get(str(row["object"]), "tab:gray")


def _phase_bounds(rows: Rows, t_end: float) -> list[float]:
    """The median phases: 0, the median reach end, the median lift onset of the trials with
    a lift (the trial's end if none lifts), the trial's end."""
    ends = [float(r["reach_end_s"]) for r in rows]
    lifts = [float(r["lift_onset_s"]) for r in rows if np.isfinite(r["lift_onset_s"])]
    return [0.0, float(np.median(ends)), float(np.median(lifts)) if lifts else t_end, t_end]


def _shade_phases(ax: Any, bounds: Sequence[float]) -> None:
    for k in range(3):
        ax.axvspan(bounds[k], bounds[k + 1], color=_PHASE_COLOURS[k], zorder=-2, lw=0)


def _speed_panel(ax: Any, rows: Rows, t_end: float, score_from_s: float) -> None:
    """The hand speed of every trial over the whole trial (log scale), with the reach's end
    (its first contact or its stop) and the lift onset marked."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    for r in rows:
        t, v = r["series"]["time_s"], r["series"]["speed_m_s"]
        ax.plot(t, np.maximum(v, 1e-4), color=_colour(r), lw=0.7, alpha=0.8)
        end_i, lift = r["phases"]
        ax.plot(t[end_i], max(v[end_i - 1] if end_i >= 1 else v[end_i], 1e-4), "kv", ms=4)
        if lift is not None:
            ax.plot(t[lift], max(v[lift], 1e-4), "k^", ms=4)
    ax.set_yscale("log")
    ax.set_ylim(1e-3, None)
    ax.set_xlim(0, t_end)
    ax.set_ylabel("hand (wrist centre) speed, m/s")
    ax.set_xlabel("time (s)")
    ax.axvline(score_from_s, color="0.3", lw=0.8, ls=":")
    ax.set_title("hand speed, all trials; shading: median phases", fontsize=10)
    ax.legend(
        [Patch(color=col) for col in _PHASE_COLOURS]
        + [Line2D([], [], color=col) for col in _OBJECT_COLOURS.values()]
        + [
            Line2D([], [], ls="", marker="v", color="k"),
            Line2D([], [], ls="", marker="^", color="k"),
        ],
        [*_PHASE_NAMES, *_OBJECT_COLOURS, "end of the reach (contact or stop)", "lift onset"],
        fontsize=7,
        loc="lower left",
        ncol=2,
    )


def _reach_panel(ax: Any, rows: Rows) -> None:
    """Phase 1 on a linear scale: the speed profiles, their peaks and the reach's ends (the
    first contact, or the first sample after the peak below ONSET_FRACTION of it, whichever
    comes first: a reach may stop before it touches anything)."""
    for r in rows:
        t, v = r["series"]["time_s"], r["series"]["speed_m_s"]
        c = _colour(r)
        reach = t <= _REACH_S
        ax.plot(t[reach], v[reach], color=c, lw=0.9, alpha=0.85)
        ax.plot(float(r["peak_time_s"]), float(r["peak_speed_m_s"]), "o", color=c, ms=3)
        end_i, _ = r["phases"]
        if end_i >= 1:
            ax.plot(t[end_i - 1], v[end_i - 1], "kv", ms=4)
    ax.set_xlim(0, _REACH_S)
    ax.set_ylim(bottom=0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("hand speed, m/s")
    ax.set_title(
        "phase 1: the reach (dot: peak; triangle: its end, first contact or stop)", fontsize=10
    )


def _arrival_panel(ax: Any, rows: Rows) -> None:
    """The arrival speed at each trial's first contact as a fraction of its peak, against
    :data:`DECELERATED_BELOW`."""
    trials = np.array([int(r["trial"]) for r in rows])
    fracs = np.array(
        [
            float(r["object_arrival_frac"])
            if r["first_contact"].startswith("object")
            else float(r["table_arrival_frac"])
            for r in rows
        ]
    )
    ax.bar(trials, np.nan_to_num(fracs), color=[_colour(r) for r in rows])
    for x, r, f in zip(trials, rows, fracs):
        ax.text(x, np.nan_to_num(f) + 0.02, str(r["first_contact"])[:1], ha="center", fontsize=7)
    ax.axhline(DECELERATED_BELOW, color="k", lw=1.0, ls="--")
    ax.text(
        trials.max() + 0.4,
        DECELERATED_BELOW,
        " decelerated below",
        va="bottom",
        ha="right",
        fontsize=7,
    )
    ax.set_ylim(0, 1.15)
    ax.set_xticks(trials)
    ax.tick_params(axis="x", labelsize=7)
    ax.set_xlabel("trial (letter: first contact with t = table, o = object)")
    ax.set_ylabel("arrival speed / peak speed")
    ax.set_title("speed when the hand arrives at its first contact", fontsize=10)


def _twist_panel(ax: Any, rows: Rows, t_end: float) -> None:
    """The forearm twist of every trial, with the range of the hold's palm normal."""
    for r in rows:
        s = r["series"]
        ax.plot(s["time_s"], s["forearm_twist_deg"], color=_colour(r), lw=0.7, alpha=0.8)
    ax.set_xlim(0, t_end)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("forearm twist E (deg)")
    normal = np.array([float(r["hold_palm_normal_z"]) for r in rows])
    ax.set_title(
        f"forearm twist; palm normal z in the hold {np.nanmin(normal):.2f}"
        f" to {np.nanmax(normal):.2f} (+1: up)",
        fontsize=10,
    )


def _clearance_panel(ax: Any, rows: Rows, t_end: float) -> None:
    """The object's clearance above the table of every trial, cm; a fall off the table is
    clipped at the panel's floor and marked where it crosses it."""
    top = 1.0
    fell = 0
    for r in rows:
        s = r["series"]
        cm = 100 * np.asarray(s["clearance_m"], dtype=float)
        ax.plot(s["time_s"], cm, color=_colour(r), lw=0.7, alpha=0.8)
        if np.any(np.isfinite(cm)):
            top = max(top, float(np.nanmax(cm)))
        below = np.flatnonzero(cm < _FELL_BELOW_CM)
        if below.size:
            fell += 1
            ax.plot(
                s["time_s"][below[0]], _FELL_BELOW_CM, "x", color=_colour(r), ms=7, clip_on=False
            )
    ax.axhline(0, color="0.2", lw=0.8)
    ax.set_xlim(0, t_end)
    ax.set_ylim(_FELL_BELOW_CM, 1.1 * top)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("object bottom above table (cm)")
    table_frac = np.array([float(r["hold_table_touch_frac"]) for r in rows])
    fallen = f"; {fell} fell off the table (x)" if fell else ""
    ax.set_title(
        f"the object's clearance{fallen}\nhand on the table in "
        f"{100 * np.nanmean(table_frac):.0f}% of scored steps",
        fontsize=10,
    )


def _touch_panel(fig: Any, ax: Any, rows: Rows) -> None:
    """The hold's contacts per trial (the fraction of scored steps each part touches the
    object, the thumb opposes, the hand touches the table) and the strategy counts."""
    touch = np.array(
        [
            [float(r[f"hold_touch_{p}"]) for p in TOUCH_PARTS]
            + [float(r["hold_thumb_opposition_frac"]), float(r["hold_table_touch_frac"])]
            for r in rows
        ]
    )
    image = ax.imshow(touch.T, aspect="auto", cmap="Greens", vmin=0, vmax=1)
    ax.set_yticks(
        range(len(TOUCH_PARTS) + 2),
        [*(f"{p} on object" for p in TOUCH_PARTS), "thumb opposes", "hand on table"],
        fontsize=7,
    )
    trials = [int(r["trial"]) for r in rows]
    ax.set_xticks(range(len(rows)), [str(t) for t in trials], fontsize=7)
    strategies = sorted({str(r["strategy"]) for r in rows})
    ax.set_xlabel(
        "trial; strategy: "
        + ", ".join(f"{s} ({sum(r['strategy'] == s for r in rows)})" for s in strategies),
        fontsize=8,
    )
    ax.set_title("the hold: fraction of scored steps", fontsize=10)
    fig.colorbar(image, ax=ax, shrink=0.8)
