"""Throughput on random genomes (``prehension-rs bench``): control steps/s and
evaluations/s, timed in Rust around the evaluation itself (measured, never asserted)."""

from __future__ import annotations

from typing import Any

import numpy as np

from prehension_rs._native import Evaluator

__all__ = ["format_throughput", "measure_throughput"]


def measure_throughput(
    evaluator: Evaluator, genomes: int, repeats: int, seed: int
) -> dict[str, Any]:
    """Evaluates ``genomes`` random genomes (drawn from ``seed``) ``repeats`` times and
    returns the counts, the seconds and the rates."""
    rng = np.random.default_rng(seed)
    genes = rng.integers(0, 1 << 16, size=(genomes, evaluator.n_params), dtype=np.uint16)
    # Timed in Rust around the evaluation itself, without Python's overhead.
    measured = evaluator.bench(genes, repeats)
    seconds = max(float(measured["seconds"]), 1e-9)
    control_steps = int(measured["control_steps"])
    evaluations = genomes * repeats
    return {
        "threads": evaluator.threads,
        "genomes": genomes,
        "repeats": repeats,
        "evaluations": evaluations,
        "control_steps": control_steps,
        "seconds": seconds,
        "evaluations_per_s": evaluations / seconds,
        "control_steps_per_s": control_steps / seconds,
    }


def format_throughput(result: dict[str, Any], n_trials: int, steps: int) -> str:
    """The measurement as three lines (``n_trials`` trials of ``steps`` control steps)."""
    return (
        f"threads {result['threads']}, {result['evaluations']} evaluations "
        f"({n_trials} trials x {steps} steps) in {result['seconds']:.2f} s\n"
        f"control steps/s: {result['control_steps_per_s']:.0f}\n"
        f"evaluations/s:   {result['evaluations_per_s']:.3f}"
    )
