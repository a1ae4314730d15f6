"""The files of one recorded trial (``replay``, ``script --trial``, ``demo``): its time
series, its snapshots, an optional GIF and its glTF scene; and the title lines that name
the trial's score and its hold."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["hold_text", "trial_score_text", "write_replay_files"]


def write_replay_files(
    record: Mapping[str, Any],
    stem: Path,
    title: str,
    doc: dict[str, Any],
    obj: str,
    *,
    gif: bool = True,
    every: int = 4,
    progress: bool = True,
) -> list[str]:
    """Writes a recorded trial's replay files (series, snapshots, optional GIF animating
    every ``every``-th control step, glTF) as ``stem`` + suffix; returns their paths."""
    from prehension_rs import plots
    from prehension_rs.errors import TrialDivergedError
    from prehension_rs.viz.gltf import write_glb

    steps = len(record["time_s"])
    if steps < 2:
        raise TrialDivergedError(
            f"the trial diverged after {steps} control step(s) (its physics blew up: "
            "non-finite or runaway state), so there is nothing to draw; check the config's "
            "values (--set) for extreme numbers"
        )

    trials, scene = doc["trials"], doc["scene"]
    dt = float(doc["physics"]["control_dt_s"])
    written = [
        plots.plot_time_series(
            record,
            f"{stem}_series.png",
            title=title,
            score_from_s=dt * int(trials["score_from_step"]),
            table_top_z_m=float(scene["table_top_z_m"]),
        ),
        plots.plot_snapshots(
            record, f"{stem}_snapshots.png", object_kind=obj, scene=scene, title=title
        ),
    ]
    if gif:
        written.append(
            plots.animate_trial(
                record,
                f"{stem}.gif",
                object_kind=obj,
                scene=scene,
                title=title,
                every=every,
                progress=progress,
            )
        )
    # Last: a record it cannot export (a diverged trial's non-finite poses) is a GltfError.
    written.append(write_glb(record, f"{stem}.glb", object_kind=obj, config=doc))
    return [str(p) for p in written]


def trial_score_text(share: float, n_trials: int) -> str:
    """A trial's score on its own 0..1 scale (1: grasped in every scored step) and, labelled,
    its share of F (eq. 3 sums the shares of the ``n_trials`` trials)."""
    return f"F of trial {share * n_trials:.3f} of 1 (share of F {share:.4g})"


def hold_text(outcome: dict[str, Any]) -> str:
    """A recorded trial's ``outcome``: its grasp steps, longest run of them and whether it
    held the object."""
    held = "yes" if bool(outcome["held"]) else "no"
    return (
        f"grasp {int(outcome['grasp_steps'])} steps, longest run "
        f"{int(outcome['longest_grasp_run'])}, held {held}"
    )
