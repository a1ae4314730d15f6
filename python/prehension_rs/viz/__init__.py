"""Figures of a run, by concern: 2-D figures (:mod:`.figures`: fitness curves, Figure 5; the
position-test heat maps, Figure 7; the object-test bars, Figure 9; :mod:`.best`: those two
for the best replications side by side), a trial's time series
(:mod:`.time_series`, Figure 6), the 3-D geometry of a recorded trial (:mod:`.geometry`),
its snapshots and animation (:mod:`.animation`) and its glTF export (:mod:`.gltf`); the
views and the export share their rotations and meshes (:mod:`._mesh`) and the core's link
tree (:mod:`._common`).

Everything is drawn headless with matplotlib's Agg backend from arrays that Rust produced;
no function here simulates anything.
"""

from __future__ import annotations

from prehension_rs.viz._common import FINGERS, TOUCH_NAMES
from prehension_rs.viz.animation import animate_trial, plot_snapshots, snapshot_figure, trial_views
from prehension_rs.viz.best import plot_best_objects, plot_best_positions
from prehension_rs.viz.figures import (
    plot_fitness,
    plot_objects,
    plot_position_files,
    plot_positions,
    plot_study,
)
from prehension_rs.viz.geometry import object_near, skeleton
from prehension_rs.viz.time_series import plot_time_series

__all__ = [
    "FINGERS",
    "TOUCH_NAMES",
    "animate_trial",
    "object_near",
    "plot_best_objects",
    "plot_best_positions",
    "plot_fitness",
    "plot_objects",
    "plot_position_files",
    "plot_positions",
    "plot_snapshots",
    "plot_study",
    "plot_time_series",
    "skeleton",
    "snapshot_figure",
    "trial_views",
]
