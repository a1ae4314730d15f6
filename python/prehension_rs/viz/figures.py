"""2-D figures of a run: fitness curves (Figure 5), the position-test heat maps (Figure 7)
and the object-test bars (Figure 9); a trial's time series (Figure 6) is
:mod:`.time_series`."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Optional

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib.lines import Line2D

from prehension_rs._native import HELD_MIN_RUN_STEPS
from prehension_rs.viz._common import PathLike, _save, _save_file

# --- Figure 5 -------------------------------------------------------------------------------


def plot_fitness(
    histories: dict[int, dict[str, npt.NDArray[np.float64]]],
    out: PathLike,
    *,
    title: str = "Fitness per generation",
    formats: Sequence[str] = ("png", "svg"),
    n_trials: Optional[int] = None,
) -> list[Path]:
    """Best (solid) and mean (dashed) fitness per generation of every replication, and
    below them the trials that each generation's best genome held (``best_held_trials`` of
    history.csv; a run saved before that column has none to draw), up to ``n_trials``."""
    fig, (ax, ax_held) = plt.subplots(
        2,
        1,
        figsize=(8.0, 6.4),
        dpi=150,
        sharex=True,
        gridspec_kw={"height_ratios": (2.0, 1.0)},
    )
    cmap = plt.get_cmap("tab10")
    drawn = False
    for i, (rep, h) in enumerate(sorted(histories.items())):
        colour = cmap(i % 10)
        gen = h.get("generation", np.arange(len(h.get("best", []))))
        ax.plot(gen, h["best"], color=colour, linewidth=1.8, label=f"replication {rep}")
        ax.plot(gen, h["mean"], color=colour, linewidth=1.0, linestyle="--", alpha=0.75)
        held = np.asarray(h.get("best_held_trials", np.full(len(gen), np.nan)), dtype=float)
        if len(held) and not np.all(np.isnan(held)):
            ax_held.step(gen, held, where="post", color=colour, linewidth=1.4)
            drawn = True
    ax.set_ylabel("fitness F (eq. 3)")
    ax.set_title(title)
    ax_held.set_xlabel("generation")
    ax_held.set_ylabel("trials held\nby the best")
    if not drawn:
        ax_held.text(
            0.5,
            0.5,
            "no held-trial counts in history.csv (a run saved before they were logged)",
            ha="center",
            va="center",
            fontsize=8,
            color="0.4",
            transform=ax_held.transAxes,
        )
    for a in (ax, ax_held):
        a.grid(True, alpha=0.3)
        a.set_xlim(left=0)
        a.set_ylim(bottom=0)
        a.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    if n_trials:
        ax_held.set_ylim(0, n_trials + 0.5)
    ax_held.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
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
    condition's own rule), one line per seed, and the held trials of the best genomes summed
    over the seeds, one colour per condition."""
    fig, (ax_f, ax_h) = plt.subplots(1, 2, figsize=(11.0, 4.2), dpi=150)
    cmap = plt.get_cmap("tab10")
    for i, (name, reps) in enumerate(histories.items()):
        colour = cmap(i % 10)
        held: dict[float, float] = {}
        for j, (_, h) in enumerate(sorted(reps.items())):
            gen = h.get("generation", np.arange(len(h.get("best", []))))
            label = name if j == 0 else None
            ax_f.plot(gen, h["best"], color=colour, linewidth=1.2, alpha=0.85, label=label)
            for g, n in zip(gen, h.get("best_held_trials", np.zeros(len(gen)))):
                held[float(g)] = held.get(float(g), 0.0) + (0.0 if np.isnan(n) else float(n))
        if held:
            # Offset a little per condition, so that equal counts stay visible.
            gens = sorted(held)
            counts = [held[g] + 0.04 * i for g in gens]
            ax_h.step(gens, counts, where="post", color=colour, linewidth=1.4, label=name)
    ax_f.set_ylabel("best fitness F (own rule)")
    ax_h.set_ylabel("held trials of the best genomes, all seeds")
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


# --- Figure 7 -------------------------------------------------------------------------------


#: The default panels of the position maps: (column, colour-bar label).
_POSITION_VALUES: tuple[tuple[str, str], ...] = (
    ("grasp_rate", "fraction of trials with a grasp"),
    ("held_rate", "fraction of trials that held the object"),
)


def plot_positions(
    rows: list[dict[str, Any]],
    xs: npt.NDArray[np.float64],
    ys: npt.NDArray[np.float64],
    out_file: PathLike,
    *,
    title: str,
    values: Sequence[tuple[str, str]] = _POSITION_VALUES,
) -> Path:
    """Per object, one heat map of each (column, label) of ``values`` (default: the grasp
    rate above the held rate): the column over the grid, left/right across and near/far up,
    seen from above as the robot sees the table (its right on the right)."""
    return _save_file(_positions_figure(rows, xs, ys, title, values), out_file)


def plot_position_files(
    rows: list[dict[str, Any]],
    xs: npt.NDArray[np.float64],
    ys: npt.NDArray[np.float64],
    out: PathLike,
    stem: str,
    *,
    title: str,
    formats: Sequence[str] = ("png", "svg"),
) -> list[Path]:
    """The heat maps of :func:`plot_positions` as ``out/stem.<format>`` for each of
    ``formats`` (default PNG and SVG, as ``plot_objects`` writes), drawn once."""
    return _save(_positions_figure(rows, xs, ys, title, _POSITION_VALUES), Path(out), stem, formats)


def _positions_figure(
    rows: list[dict[str, Any]],
    xs: npt.NDArray[np.float64],
    ys: npt.NDArray[np.float64],
    title: str,
    values: Sequence[tuple[str, str]],
) -> Any:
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
    return fig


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
    image = None
    for ax, obj in zip(axes, objects):
        image = position_map(ax, rows, obj, xs, ys, value)
        ax.set_title(f"{obj}: {value.replace('_', ' ')}")
    assert image is not None
    fig.colorbar(image, ax=list(axes), label=label, shrink=0.8)


def position_map(
    ax: Any,
    rows: list[dict[str, Any]],
    obj: str,
    xs: npt.NDArray[np.float64],
    ys: npt.NDArray[np.float64],
    value: str,
) -> Any:
    """The heat map of column ``value`` of the position-test ``rows`` of object ``obj`` on
    ``ax``, each cell labelled with its value (rates on 0..1): y from the robot's left
    (+y) to its right across, x from near (bottom) to far (top). Returns the image, for a
    colour bar."""
    hi = max(1e-12, max(float(r[value]) for r in rows))
    vmax = 1.0 if value in ("grasp_rate", "held_rate", "mean_grasp_fraction") else hi
    dx = (xs[1] - xs[0]) if len(xs) > 1 else 0.01
    dy = (ys[1] - ys[0]) if len(ys) > 1 else 0.01
    extent = (
        100 * (ys[-1] + dy / 2),
        100 * (ys[0] - dy / 2),
        100 * (xs[0] - dx / 2),
        100 * (xs[-1] + dx / 2),
    )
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
    ax.set_xlabel("y (cm): robot's left  <->  right")
    return image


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
    labels, grasp, held, fitness, n_training = object_rates(rows)
    x = np.arange(len(labels))
    width = 0.27
    fig, ax = plt.subplots(figsize=(1.2 * len(labels) + 1.6, 5.0), dpi=150, layout="constrained")
    if n_training:
        ax.axvspan(-0.5, n_training - 0.5, color="0.9", zorder=0)
        ax.axvline(n_training - 0.5, color="0.5", linewidth=0.8, linestyle="--", zorder=1)
    _object_bars(ax, x, width, grasp, held, fitness)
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


def object_rates(
    rows: list[dict[str, Any]],
) -> tuple[list[str], list[float], list[float], list[float], int]:
    """Per object (the ``training`` group's first), its tick label, grasp rate, held rate
    and F over its trials; and how many objects the ``training`` group has."""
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
    n_training = sum(1 for group, _ in groups if group == "training")
    return labels, grasp, held, fitness, n_training


def _object_bars(
    ax: Any,
    x: npt.NDArray[np.int_],
    width: float,
    grasp: list[float],
    held: list[float],
    fitness: list[float],
) -> None:
    """The three bars of each object, labelled with their values."""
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
