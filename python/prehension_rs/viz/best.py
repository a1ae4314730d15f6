"""The paper's figures of several replications side by side: Figure 7 (the best genomes of
the best replications over the grid of object positions) and Figure 9 (the same genomes with
each test object). Each is drawn from the rows of one replication's test, as
``analysis.position_test`` and ``analysis.object_test`` return them, best replication
first."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

from prehension_rs.viz._common import PathLike, _save
from prehension_rs.viz.figures import object_rates, position_map

__all__ = ["plot_best_objects", "plot_best_positions"]

#: One colour per replication (Okabe-Ito, then greys): distinct for colour-blind eyes.
_REPLICATION_COLOURS = (
    "#0072B2",
    "#E69F00",
    "#009E73",
    "#CC79A7",
    "#56B4E9",
    "#D55E00",
    "#F0E442",
    "#000000",
    "#777777",
    "#BBBBBB",
)


def plot_best_positions(
    per_replication: Sequence[list[dict[str, Any]]],
    names: Sequence[str],
    xs: npt.NDArray[np.float64],
    ys: npt.NDArray[np.float64],
    out: PathLike,
    stem: str,
    *,
    title: str,
    formats: Sequence[str] = ("png", "svg"),
) -> list[Path]:
    """Figure 7: one column per replication (``names[j]`` heads the rows of
    ``per_replication[j]``), one row per object, each panel the held rate over the grid of
    positions; one colour bar for all. Writes ``out/stem.<format>`` for each format."""
    if not per_replication or len(per_replication) != len(names):
        raise ValueError("plot_best_positions needs one name per replication, at least one")
    objects = list(dict.fromkeys(r["object"] for r in per_replication[0]))
    fig, axes = plt.subplots(
        len(objects),
        len(per_replication),
        figsize=(3.4 * len(per_replication) + 1.6, 4.2 * len(objects)),
        dpi=130,
        layout="constrained",
        squeeze=False,
    )
    image = None
    for j, (rows, name) in enumerate(zip(per_replication, names)):
        for i, obj in enumerate(objects):
            ax = axes[i][j]
            image = position_map(ax, rows, obj, xs, ys, "held_rate")
            ax.set_title(f"{name}\n{obj}", fontsize=9)
    assert image is not None
    fig.colorbar(
        image, ax=[a for row in axes for a in row], label="held rate (of the trials)", shrink=0.8
    )
    fig.supylabel("x (cm): near  <->  far", fontsize=10)
    fig.suptitle(title, fontsize=11)
    return _save(fig, Path(out), stem, formats)


def plot_best_objects(
    per_replication: Sequence[list[dict[str, Any]]],
    names: Sequence[str],
    out: PathLike,
    stem: str,
    *,
    title: str,
    formats: Sequence[str] = ("png", "svg"),
) -> list[Path]:
    """Figure 9: per object (the evolution's own sphere and cylinder first, on a grey
    ground), one bar per replication: the fraction of its trials that held the object.
    ``per_replication[j]`` are one replication's object-test rows, named ``names[j]`` in
    the legend. Writes ``out/stem.<format>`` for each format."""
    if not per_replication or len(per_replication) != len(names):
        raise ValueError("plot_best_objects needs one name per replication, at least one")
    rates = [object_rates(rows) for rows in per_replication]
    labels, n_training = rates[0][0], rates[0][4]
    if any(r[0] != labels for r in rates):
        raise ValueError("plot_best_objects needs the same objects in every replication")
    k = len(per_replication)
    width = 0.8 / k
    x = np.arange(len(labels))
    fig, ax = plt.subplots(
        figsize=(max(1.1 * len(labels) * max(k, 3) / 3, 6.0) + 1.6, 5.0),
        dpi=150,
        layout="constrained",
    )
    if n_training:
        ax.axvspan(-0.5, n_training - 0.5, color="0.9", zorder=0)
        ax.axvline(n_training - 0.5, color="0.5", linewidth=0.8, linestyle="--", zorder=1)
    for j, (rate, name) in enumerate(zip(rates, names)):
        bars = ax.bar(
            x - 0.4 + width * (j + 0.5),
            rate[2],
            width,
            color=_REPLICATION_COLOURS[j % len(_REPLICATION_COLOURS)],
            zorder=2,
            label=name,
        )
        if k <= 4:
            ax.bar_label(bars, fmt="%.2f", fontsize=7, padding=1.5)
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_xlim(-0.5, len(labels) - 0.5)
    ax.set_ylim(0.0, 1.08)
    ax.set_ylabel("held rate (fraction of the trials that held the object)")
    ax.set_xlabel("object (sizes: r radius or radii x y z, h height, l total length)")
    ax.grid(True, axis="y", alpha=0.3, zorder=0)
    ax.legend(
        fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncols=min(k, 4), frameon=False
    )
    fig.suptitle(title, fontsize=10)
    return _save(fig, Path(out), stem, formats)
