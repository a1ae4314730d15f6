"""A run's ``summary.json``: written when the run stops, one entry per replication started,
and the plain line that describes an entry."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Optional

import numpy as np

from prehension_rs._native import __version__
from prehension_rs.config import EvolutionSettings
from prehension_rs.run_dir.checkpoint import RepState
from prehension_rs.run_dir.history import BEST_TRIAL_COLUMNS, COLUMN, INT_COLUMNS
from prehension_rs.run_dir.layout import CONFIG_FILE
from prehension_rs.run_dir.origin import Origin

__all__ = ["describe_result", "replication_entry", "run_summary"]


def replication_entry(
    index: int, dir_name: str, state: RepState, complete: bool, n_trials: int
) -> dict[str, Any]:
    """The entry in ``summary.json``'s ``results`` of replication ``index`` (its directory
    ``dir_name``, its state ``state``)."""
    entry: dict[str, Any] = {
        "replication": index,
        "dir": dir_name,
        "complete": complete,
        "generations_done": len(state.history),
        "evaluations": state.evaluations,
        "wall_s": state.wall_s,
        "trials": n_trials,
        "trial_order": state.trial_order,
    }
    if state.history:
        best = np.array([row[1] for row in state.history])
        first = state.history[0]
        last = state.history[-1]
        entry.update(
            first_best_fitness=first[1],
            best_fitness=last[1],
            best_generation=int(np.argmax(best)),
            final_mean_fitness=last[2],
        )
        # The last best genome's trials; None where not measured (or, for the closest
        # approach, where every trial diverged): JSON has no NaN or infinity.
        for name in BEST_TRIAL_COLUMNS:
            value = last[COLUMN[name]]
            entry[name] = (
                None if not np.isfinite(value) else int(value) if name in INT_COLUMNS else value
            )
    return entry


def run_summary(
    settings: EvolutionSettings,
    results: Sequence[Mapping[str, Any]],
    *,
    interrupted: bool,
    origin: Optional[Origin] = None,
) -> dict[str, Any]:
    """What ``summary.json`` holds: the run's budget, best replication and ``results``."""
    scored = [r for r in results if "best_fitness" in r]
    best = max(scored, key=lambda r: float(r["best_fitness"]), default=None)
    return {
        "prehension_rs_version": __version__,
        "config": CONFIG_FILE,
        "complete": not interrupted,
        "interrupted": interrupted,
        "seed": settings.seed,
        "generations": settings.generations,
        "replications": settings.replications,
        "best": None
        if best is None
        else {"replication": best["replication"], "fitness": best["best_fitness"]},
        "results": list(results),
        **({} if origin is None else {"from": origin.record()}),
    }


def describe_result(result: Mapping[str, Any]) -> str:
    """One plain line on a replication's result (an entry of ``summary["results"]``): its
    best fitness and how its best genome did, e.g. ``rep 0: best F 0.0007, closest approach
    3.1 cm, grasped in 2/6 trials, held in 0/6 (longest grasp 6 steps)``."""
    head = f"rep {result['replication']}:"
    if "best_fitness" not in result:
        return f"{head} no generation yet"
    parts = [f"{head} best F {float(result['best_fitness']):.4g}"]
    closest = result.get("best_min_distance_m")
    trials = result.get("trials")
    grasped, held = result.get("best_grasped_trials"), result.get("best_held_trials")
    if closest is not None:
        parts.append(f"closest approach {100.0 * float(closest):.1f} cm")
    if grasped is not None and held is not None and trials:
        longest = result.get("best_longest_grasp_run")
        steps = "" if longest is None else f" (longest grasp {int(longest)} steps)"
        parts.append(f"grasped in {int(grasped)}/{trials} trials")
        parts.append(f"held in {int(held)}/{trials}{steps}")
    return ", ".join(parts)
