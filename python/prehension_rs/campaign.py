"""The tables of a run's replications (``prehension-rs table RUN_DIR``): how far each went,
its best fitness as logged and as re-evaluated from the best genome's genes, when F first
reached 0.9, how many trials that genome holds, and the wall time; and how that genome
behaves in the trials it holds, against the paper's three phases."""

from __future__ import annotations

import os
from collections import Counter
from typing import Any, Optional

import numpy as np
import numpy.typing as npt

from prehension_rs._native import Config, ConfigError, Evaluator
from prehension_rs.behaviour import (
    LIFT_LAG_S,
    LIFT_LEAD_S,
    SUMMARY_MEASURES,
    held_by_object,
    record_behaviour,
)
from prehension_rs.errors import RunDirError
from prehension_rs.run_dir import RunData

__all__ = [
    "GOOD_F",
    "GOOD_HELD",
    "best_finished",
    "format_behaviour_markdown",
    "format_markdown",
    "replication_table",
]

#: The claim tested (issue 22): a replication succeeds when its champion, re-evaluated from
#: its genes, has F >= GOOD_F and holds at least GOOD_HELD of 18 trials (the paper: "optimal
#: or close to optimal" in 8 of 10).
GOOD_F = 0.9
GOOD_HELD = 15


def replication_table(run: RunData, threads: Optional[int] = None) -> list[dict[str, Any]]:
    """One row per replication of ``run`` that has a history: ``replication``,
    ``generations`` (done), ``of`` (the budget), ``best_f`` (the history's last best),
    ``f_again`` (its best genome re-evaluated now under the run's config), ``first_09``
    (the first generation whose best reached 0.9, or None), ``held`` (the re-evaluated
    genome's held trials), ``trials``, ``strategy`` (the strategy classes of its trials,
    from their traces), ``behaviour`` (:func:`~prehension_rs.behaviour.held_by_object` of
    those traces: per object, its trials and their held summary), ``wall_h`` (hours of
    evolution), ``trial_order`` (the ``evolution.trial_order`` it ran under, which changes
    the wall time, not the selection; None without ``evolution.early_stop``, where no order
    changes anything),
    ``success`` (F >= GOOD_F and held >= GOOD_HELD, re-evaluated). The best genomes are
    evaluated in one call."""
    budget = _budget(run)
    reps, histories, genomes = _champions(run)
    if not reps:
        return []
    ordered = bool(Config(run.config).get("evolution.early_stop"))
    genes = np.stack(genomes)
    out = Evaluator(run.config, threads).evaluate_trials(genes)
    behaviours = [record_behaviour(run.config, genome, threads=threads) for genome in genes]
    rows = []
    for i, (rep, history) in enumerate(zip(reps, histories)):
        best = history["best"]
        reached = np.flatnonzero(best >= GOOD_F)
        held = int(np.sum(out["held"][i]))
        f_again = float(out["total"][i])
        wall = history.get("wall_s")
        rows.append(
            {
                "replication": rep,
                "generations": int(best.size),
                "of": budget,
                "best_f": float(best[-1]),
                "f_again": f_again,
                "first_09": int(history["generation"][reached[0]]) if reached.size else None,
                "held": held,
                "trials": run.n_trials,
                "wall_h": float(wall[-1]) / 3600.0 if wall is not None and wall.size else None,
                "strategy": _strategy_counts(behaviours[i]),
                "behaviour": held_by_object(behaviours[i]),
                "trial_order": run.trial_order(rep) if ordered else None,
                "success": f_again >= GOOD_F and held >= GOOD_HELD,
            }
        )
    return rows


def best_finished(run: RunData, n: int, threads: Optional[int] = None) -> list[dict[str, Any]]:
    """The ``n`` best finished replications of ``run`` (those with every generation of the
    budget done), best first: ``replication``, ``f_again`` (its best genome re-evaluated
    from its genes under the run's config), ``held`` (that genome's held trials) and
    ``genome`` (its genes, of its history's last generation: :meth:`RunData.champion`). Ranked
    by F, then by held trials, then by replication number; fewer than ``n`` if fewer have
    finished. RunDirError if none has."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ConfigError(f"best_finished needs n, an integer >= 1, got {n!r}")
    budget = _budget(run)
    # Only the finished ones are paired with their genomes: one still running is no candidate.
    found = run.histories()
    finished = [rep for rep, h in found.items() if h["best"].size >= budget]
    reps, histories, genomes = _champions(run, finished, found)
    done = [i for i, h in enumerate(histories) if h["best"].size >= budget]
    if not done:
        raise RunDirError(
            f"{os.fspath(run.path)!r} has no finished replication (all {budget} generations "
            "done) yet: name replications with --replication K"
        )
    genes = np.stack([genomes[i] for i in done])
    out = Evaluator(run.config, threads).evaluate_trials(genes)
    ranked = [
        {
            "replication": reps[j],
            "f_again": float(out["total"][i]),
            "held": int(np.sum(out["held"][i])),
            "genome": genes[i],
        }
        for i, j in enumerate(done)
    ]
    ranked.sort(key=lambda r: (-r["f_again"], -r["held"], r["replication"]))
    return ranked[:n]


def _budget(run: RunData) -> int:
    return int(Config(run.config).get("evolution.generations"))


def _champions(
    run: RunData,
    reps: Optional[list[int]] = None,
    found: Optional[dict[int, dict[str, Any]]] = None,
) -> tuple[list[int], list[dict[str, Any]], list[npt.NDArray[np.uint16]]]:
    """The replications ``reps`` of ``run`` (default: those with at least one generation in
    their history), their histories and the best genomes of their last generations, each
    history cut to the generations its best genomes were saved for
    (:meth:`RunData.champion`). ``found``: :meth:`RunData.histories`, if already read; each
    history is read once."""
    found = run.histories() if found is None else found
    reps = list(found) if reps is None else reps
    pairs = [run.champion(rep, found.get(rep)) for rep in reps]
    return reps, [h for h, _ in pairs], [g for _, g in pairs]


def _strategy_counts(rows: list[dict[str, Any]]) -> str:
    """The strategy classes of a genome's trials, most frequent first: ``cradled on the
    table 16, touched 2``."""
    counts = Counter(str(row["strategy"]) for row in rows)
    return ", ".join(f"{name} {k}" for name, k in counts.most_common())


def format_markdown(rows: list[dict[str, Any]]) -> str:
    """``rows`` of :func:`replication_table` as a Markdown table, with a last line counting
    the successes among the replications shown."""
    head = (
        "| replication | generations | best F (logged) | F re-evaluated | first gen. F >= 0.9 "
        "| trials held | strategies (trials) | wall time (h) | F >= 0.9 and >= 15 held |\n"
        "|---:|---:|---:|---:|---:|---:|:---|---:|:---:|"
    )
    lines = [head]
    for r in rows:
        first = "-" if r["first_09"] is None else str(r["first_09"])
        wall = "-" if r["wall_h"] is None else f"{r['wall_h']:.2f}"
        lines.append(
            f"| {r['replication']} | {r['generations']}/{r['of']} | {r['best_f']:.5f} "
            f"| {r['f_again']:.5f} | {first} | {r['held']}/{r['trials']} | {r['strategy']} "
            f"| {wall} "
            f"| {'yes' if r['success'] else 'no'} |"
        )
    done = [r for r in rows if r["generations"] >= r["of"]]
    good = sum(r["success"] for r in done)
    lines.append("")
    lines.append(
        f"{good} of {len(done)} finished replications succeed "
        f"({len(rows) - len(done)} still running; the paper: 8 of 10)."
    )
    if {r["trial_order"] for r in rows} - {"trial", None}:
        lines.append("")
        lines.append(_orders_line([r for r in rows if r["trial_order"] is not None]))
    return "\n".join(lines)


def _orders_line(rows: list[dict[str, Any]]) -> str:
    """Which replications ran their trials in which ``evolution.trial_order``: a line under
    the table wherever an order other than the default was used."""
    by_order: dict[str, list[int]] = {}
    for r in rows:
        by_order.setdefault(r["trial_order"], []).append(r["replication"])
    parts = [
        f"{_TRIAL_ORDER_NAMES.get(order, order)} in replication{'s' if len(reps) > 1 else ''} "
        f"{_spans(reps)}"
        for order, reps in by_order.items()
    ]
    return (
        f"Trials run {'; '.join(parts)} (`evolution.trial_order`: the same selection and "
        "best genomes, fewer trials simulated, so wall times differ)."
    )


#: How the table names the values of ``evolution.trial_order``.
_TRIAL_ORDER_NAMES = {
    "trial": "in trial order",
    "parent_weakest_first": "their parent's weakest first",
}


def _spans(numbers: list[int]) -> str:
    """``[0, 1, 2, 5]`` as ``0-2, 5``."""
    spans: list[list[int]] = []
    for n in numbers:
        if spans and n == spans[-1][1] + 1:
            spans[-1][1] = n
        else:
            spans.append([n, n])
    return ", ".join(str(a) if a == b else f"{a}-{b}" for a, b in spans)


#: The measures of the behaviour table, after the replication, the object, its held trials
#: and their decelerated reaches: columns of :data:`~prehension_rs.behaviour.SUMMARY_MEASURES`,
#: whose labels and formats the table takes.
_TABLE_MEASURES: tuple[str, ...] = (
    "peak_speed_m_s",
    "closing_hand_speed_mean_m_s",
    "object_moved_at_grasp_m",
    "lift_shoulder_flexion_deg",
    "lift_shoulder_rotation_deg",
    "lift_forearm_twist_deg",
    "lift_wrist_flexion_deg",
    "peak_clearance_m",
    "hold_clearance_table_m",
    "hold_palm_normal_z",
    "hold_table_touch_frac",
)


def format_behaviour_markdown(rows: list[dict[str, Any]]) -> str:
    """The ``behaviour`` of ``rows`` (of :func:`replication_table`) as a Markdown table:
    per replication and object, over the trials its best genome holds, how many reaches
    arrive decelerated and the median of the measures that compare with the paper's phases
    (the reach, the closing, the lift's rotation, the hold). One row per object, since a
    genome may lift the sphere one way and the cylinder another."""
    spec = {column: (label, fmt) for label, column, _, fmt in SUMMARY_MEASURES}
    head = ["replication", "object", "trials held", "reaches decelerated"]
    head += [spec[column][0] for column in _TABLE_MEASURES]
    lines = [
        "| " + " | ".join(head) + " |",
        "|" + "|".join(":---" if h == "object" else "---:" for h in head) + "|",
    ]
    for r in rows:
        for name, trials, b in r["behaviour"]:
            n = b["held"]
            cells = [
                str(r["replication"]),
                name or "-",
                f"{n}/{trials}",
                f"{b['decelerated']}/{n}" if n else "-",
            ]
            for column in _TABLE_MEASURES:
                span = b["measures"][column]
                cells.append("-" if span is None else f"{span[2]:{spec[column][1]}}")
            lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append(
        "Medians over the trials each best genome holds, per object (`prehension-rs behaviour "
        "RUN_DIR --replication K` prints their ranges); the lift's rotation runs from "
        f"{LIFT_LEAD_S} s before the lift onset to {LIFT_LAG_S} s after it."
    )
    return "\n".join(lines)
