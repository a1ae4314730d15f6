"""Figures of a run: the import path of :mod:`prehension_rs.viz`, where they now live by
concern (figures, geometry, animation)."""

from __future__ import annotations

from prehension_rs.viz import (
    FINGERS,
    TOUCH_NAMES,
    animate_trial,
    object_near,
    plot_fitness,
    plot_objects,
    plot_positions,
    plot_snapshots,
    plot_study,
    plot_time_series,
    skeleton,
    snapshot_figure,
    trial_views,
)

__all__ = [
    "FINGERS",
    "TOUCH_NAMES",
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
