"""Exact pruning on a late population (issue 15): plain evaluation beside early termination.

    python benches/prune_late.py RUN_DIR [--replication 0] [--threads 2] [--json FILE]

Takes a run's last checkpoint (e.g. ``results/paper``, whose parents hold the object),
breeds the next generation exactly as ``evolve --resume`` would (the same RNG state), and
evaluates its new genomes three ways on the same pool, timed one after the other:

- ``plain``: every trial of every genome;
- ``early stop``: ``evolution.early_stop`` as the GA runs it (trials in trial order, a genome
  stopped once it cannot reach the lowest fitness of the parents' intact copies);
- ``weakest first``: the same bound, each genome's trials in the order of its parent's
  weakest trials first (the parents' per-trial outcomes are measured first, untimed).

It prints per mode the wall time, the trials simulated (at least one step) and the genomes
stopped, and checks that the selection (the parents of the generation after) is the same in
all three and that every genome not stopped has its plain fitness bit for bit. Nothing is
asserted about speed: it is measured. Nothing in the run directory is written.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from prehension_rs import Evaluator
from prehension_rs.analysis import open_run
from prehension_rs.config import ConfigSource, EvolutionSettings
from prehension_rs.ga import TruncationGA, make_rng, rank
from prehension_rs.run_dir.checkpoint import load_checkpoint, resume_identity
from prehension_rs.run_dir.origin import checkpoint_digests, recorded_population_sha256


def _generation(
    run: Path, replication: int, evaluator: Evaluator, resolved: ConfigSource
) -> TruncationGA:
    """The run's GA restored from its checkpoint as ``evolve --resume`` restores it (the same
    identity check, reader and settings), with the next generation bred."""
    settings = EvolutionSettings.from_config(resolved)
    ga = TruncationGA(
        evaluator.n_params,
        population=settings.population,
        parents=settings.parents,
        copies_per_parent=settings.copies_per_parent,
        mutation_rate=settings.mutation_rate,
        rng=make_rng(settings.seed, replication),
    )
    identity = resume_identity(run / "config.toml", resolved)
    load_checkpoint(
        run / f"rep_{replication:02d}" / "checkpoint.npz",
        ga,
        digests=checkpoint_digests(identity, recorded_population_sha256(run)),
        replication=replication,
    )
    ga.ask()  # breeds the next generation: its new genomes are ``ga.pending``
    return ga


def _started(trial_fitness: np.ndarray, orders: np.ndarray, bound: float) -> int:
    """Trials started under the stop rule, at trial granularity: trial k (in run order) starts
    while the trials run so far plus a perfect score in every trial left reach ``bound``."""
    n, nt = trial_fitness.shape
    run = np.take_along_axis(trial_fitness, orders, axis=1)
    before = np.concatenate([np.zeros((n, 1)), np.cumsum(run, axis=1)[:, :-1]], axis=1)
    upper = before + (nt - np.arange(nt)) / nt
    alive = np.cumprod(upper >= bound, axis=1)
    return int(alive.sum())


def _what_if(
    trial_fitness: np.ndarray, weakest: np.ndarray, bounds: list[float]
) -> dict[float, tuple[int, int]]:
    canonical = np.broadcast_to(np.arange(trial_fitness.shape[1]), trial_fitness.shape)
    return {
        b: (_started(trial_fitness, canonical, b), _started(trial_fitness, weakest, b))
        for b in bounds
    }


def _timed_modes(
    evaluator: Evaluator, children: np.ndarray, bounds: list[float], orders: np.ndarray
) -> dict[str, dict[str, Any]]:
    """The new genomes evaluated plain, with early stop and weakest trials first, one after
    the other on the same pool: per mode its wall time, trials run, genomes stopped, totals
    and per-trial fitness."""
    modes: dict[str, dict[str, Any]] = {}
    for name, kwargs in (
        ("plain", {}),
        ("early stop", {"bounds": bounds}),
        ("weakest first", {"bounds": bounds, "orders": orders.tolist()}),
    ):
        started = time.perf_counter()
        out = evaluator.evaluate_trials(children, **kwargs)
        seconds = time.perf_counter() - started
        stopped = np.asarray(out.get("stopped", np.zeros(len(children), dtype=bool)))
        modes[name] = {
            "seconds": seconds,
            "trials_run": int(np.isfinite(out["min_distance_m"]).sum()),
            "stopped": int(stopped.sum()),
            "total": np.asarray(out["total"]),
            "stopped_mask": stopped,
            "fell": int(np.asarray(out["fell"]).sum()),
            "trial_fitness": np.asarray(out["fitness"]),
        }
    return modes


def _same_selection(
    ga: TruncationGA, pending: np.ndarray, modes: dict[str, dict[str, Any]]
) -> bool | None:
    """Whether every mode selects the same next parents as the plain one; None (after an
    error line) if a genome a mode did not stop lost its plain fitness."""
    plain = modes["plain"]["total"]
    selections = {}
    for name, mode in modes.items():
        keep = ~mode["stopped_mask"]
        if not np.array_equal(mode["total"][keep].view(np.uint64), plain[keep].view(np.uint64)):
            print(f"error: {name}: a genome not stopped lost its plain fitness", file=sys.stderr)
            return None
        fitness = ga.fitness.copy()
        fitness[pending] = mode["total"]
        selections[name] = rank(fitness)[: ga.parents]
    return all(np.array_equal(s, selections["plain"]) for s in selections.values())


def _print_modes(
    modes: dict[str, dict[str, Any]],
    what_if: dict[float, tuple[int, int]],
    trials_all: int,
    same: bool,
) -> None:
    """The table of the modes, the selection check and the trials a higher bound starts."""
    print(f"{'mode':<14} {'seconds':>8} {'speed-up':>8} {'trials run':>11} {'stopped':>8}")
    base = modes["plain"]["seconds"]
    for name, mode in modes.items():
        print(
            f"{name:<14} {mode['seconds']:>8.1f} {base / mode['seconds']:>8.2f} "
            f"{mode['trials_run']:>5}/{trials_all:<5} {mode['stopped']:>8}"
        )
    print(f"selection (the next parents) identical in all modes: {same}")
    print(f"trials whose object fell off the table (plain): {modes['plain']['fell']}/{trials_all}")
    print(
        "trials that would start at a higher bound (from the plain per-trial fitness; a stop "
        "inside a trial makes the real count smaller):"
    )
    print(f"{'bound':>7} {'in trial order':>15} {'weakest first':>14}")
    for b, (canonical, weakest) in what_if.items():
        print(f"{b:>7.3f} {canonical:>9}/{trials_all:<5} {weakest:>8}/{trials_all:<5}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path, help="a run directory with rep_NN/checkpoint.npz")
    parser.add_argument("--replication", type=int, default=0)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--json", type=Path, help="also write the numbers to this file")
    args = parser.parse_args(argv)
    config = args.run / "config.toml"
    if not config.exists():
        print(f"error: {config} does not exist (give a run directory)", file=sys.stderr)
        return 2
    resolved = open_run(args.run).config  # the run's own settings, absent keys as it ran
    evaluator = Evaluator(resolved, args.threads)
    ga = _generation(args.run, args.replication, evaluator, resolved)
    pending = ga.pending
    children = ga.population[pending]
    copies = ga.copies_per_parent
    bound = ga.stop_bound()
    # The parents' intact copies (every copies-th row) and their per-trial outcomes.
    intact = np.arange(0, ga.population_size, copies)
    parent_trials = evaluator.evaluate_trials(ga.population[intact])["fitness"]
    parent_of = pending // copies
    orders = np.argsort(parent_trials[parent_of], axis=1, kind="stable")

    modes = _timed_modes(evaluator, children, [bound] * len(children), orders)
    trials_all = len(children) * evaluator.n_trials
    same = _same_selection(ga, pending, modes)
    if same is None:
        return 1
    print(
        f"{args.run} replication {args.replication}, generation {ga.generation}: "
        f"{len(children)} new genomes x {evaluator.n_trials} trials on {evaluator.threads} "
        f"threads; bound (lowest parent) F = {bound:.5f}, "
        f"best parent F = {np.nanmax(ga.fitness):.5f}"
    )
    what_if = _what_if(modes["plain"]["trial_fitness"], orders, [bound, 0.25, 0.5, 0.75])
    _print_modes(modes, what_if, trials_all, same)
    if args.json:
        report = {
            "run": str(args.run),
            "generation": ga.generation,
            "bound": bound,
            "threads": evaluator.threads,
            "genomes": len(children),
            "selection_identical": same,
            "what_if": {str(b): list(v) for b, v in what_if.items()},
            "modes": {
                k: {key: v[key] for key in ("seconds", "trials_run", "stopped", "fell")}
                for k, v in modes.items()
            },
        }
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
