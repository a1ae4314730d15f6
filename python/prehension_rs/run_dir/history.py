"""The layout of a replication's ``history.csv``: its columns, how a row's best-genome
columns are measured from an evaluation's per-trial outcomes, writing it and reading it back
(also in the first layout, before the best-genome columns existed)."""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple, Optional, Union

import numpy as np
import numpy.typing as npt

from prehension_rs._files import check_path
from prehension_rs._inputs import read_text
from prehension_rs._native import Config
from prehension_rs.errors import RunDirError

__all__ = [
    "ADDED_COLUMNS",
    "BEST_TRIAL_COLUMNS",
    "COLUMN",
    "FIRST_LAYOUT",
    "HISTORY_COLUMNS",
    "INT_COLUMNS",
    "HistoryLimits",
    "check_rows",
    "current_layout",
    "history_text",
    "read_history",
    "trial_metrics",
]

#: Columns of ``history.csv`` measured on the generation's best genome, from the per-trial
#: outcomes of the evaluation that gave its fitness: the grasped share of its scored steps,
#: its trials with a grasp, its trials that held the object (``held``: at least
#: ``HELD_MIN_RUN_STEPS`` consecutive grasp steps and grasped at the last step), its longest
#: run of consecutive grasp steps (the maximum over its trials) and its closest approach (the
#: minimum over its trials of the hand-object distance, m; ``inf`` if every trial diverged).
BEST_TRIAL_COLUMNS: tuple[str, ...] = (
    "best_grasp_fraction",
    "best_grasped_trials",
    "best_held_trials",
    "best_longest_grasp_run",
    "best_min_distance_m",
)

#: Columns of ``history.csv``; ``evaluations`` is cumulative and ``wall_s`` is cumulative
#: wall time of the replication (including time before a resume; with concurrent
#: replications, each one counts the whole time of the steps it took part in). ``wall_s``
#: stays the last column.
HISTORY_COLUMNS: tuple[str, ...] = (
    "generation",
    "best",
    "mean",
    "worst",
    *BEST_TRIAL_COLUMNS,
    "evaluations",
    "wall_s",
)
INT_COLUMNS = frozenset(
    {
        "generation",
        "evaluations",
        "best_grasped_trials",
        "best_held_trials",
        "best_longest_grasp_run",
    }
)
COLUMN = {name: i for i, name in enumerate(HISTORY_COLUMNS)}
#: Columns added after the first layout: an older ``history.csv`` or checkpoint lacks them
#: (they read as NaN, and a resumed run measures them again from its next generation on).
ADDED_COLUMNS = BEST_TRIAL_COLUMNS[1:]
#: The first layout's columns: every row of a history.csv has them, as finite numbers.
FIRST_LAYOUT = tuple(name for name in HISTORY_COLUMNS if name not in ADDED_COLUMNS)


def history_text(rows: Sequence[Sequence[float]]) -> str:
    """The text of a ``history.csv`` of ``rows`` (in HISTORY_COLUMNS): counts as integers,
    every other number (and a count not measured) as its ``repr``."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(HISTORY_COLUMNS)
    for row in rows:
        writer.writerow(
            [
                str(int(v)) if name in INT_COLUMNS and np.isfinite(v) else repr(v)
                for name, v in zip(HISTORY_COLUMNS, row)
            ]
        )
    return buffer.getvalue()


def read_history(path: Union[str, os.PathLike[str]]) -> list[dict[str, float]]:
    """Rows of a ``history.csv`` as dicts of numbers (count columns as ints, a count not
    measured as NaN). A file of an older layout, without the newer best-genome columns
    (``best_grasped_trials``, ``best_held_trials``, ``best_longest_grasp_run``,
    ``best_min_distance_m``), reads with those columns NaN. Only those columns may be NaN
    (not measured; ``best_min_distance_m`` may be ``inf``): RunDirError, naming the line, for
    a row with a field that is not a number or a field too many or too few, whose
    generation, fitness, grasp fraction, evaluations or wall time is not a finite number,
    or whose generation is not its row's number (0, 1, 2, ...): a damaged file, not one
    ``evolve`` wrote."""
    check_path(path, "history", RunDirError)
    shown = repr(os.fspath(path))
    text = read_text(path, what="history", error=RunDirError)
    with io.StringIO(text, newline="") as handle:
        reader = csv.DictReader(handle)
        missing = [name for name in ADDED_COLUMNS if name not in (reader.fieldnames or ())]
        rows: list[dict[str, float]] = []
        for row in reader:
            where = f"{shown} line {reader.line_num}"
            if None in row or None in row.values():
                many = "more" if None in row else "fewer"
                raise RunDirError(f"{where} has {many} fields than its header: {_NOT_OURS}")
            parsed: dict[str, float] = {}
            for name, field in row.items():
                try:
                    parsed[name] = _number(name, field)
                except ValueError:
                    raise RunDirError(
                        f"{where}: {name} is {field[:40]!r}, not a number: {_NOT_OURS}"
                    ) from None
            for name in FIRST_LAYOUT:
                if name in parsed and not math.isfinite(parsed[name]):
                    raise RunDirError(
                        f"{where}: {name} is {row[name]!r}, not a finite number: {_NOT_OURS}"
                    )
            if "generation" in parsed and parsed["generation"] != len(rows):
                raise RunDirError(
                    f"{where}: generation {row['generation']}, where evolve writes "
                    f"{len(rows)}: generations duplicated, missing or out of order, "
                    f"{_NOT_OURS}"
                )
            parsed.update((name, float("nan")) for name in missing)
            rows.append(parsed)
        return rows


_NOT_OURS = "not a history.csv as evolve writes it"

#: Columns that are fractions of the most a genome can score: F (eq. 3) and the share of
#: scored steps grasped. A little over 1 is the rounding of a sum.
_FRACTIONS = ("best", "mean", "worst", "best_grasp_fraction")
_ROUNDING = 1e-9


class HistoryLimits(NamedTuple):
    """What the evaluations of a run can log: its trials, the scored steps of each, and the
    genomes of a generation."""

    trials: int
    scored_steps: int
    population: int

    @classmethod
    def of(cls, config: Config) -> HistoryLimits:
        """The limits of a run of ``config``."""
        trials, evolution = config.get("trials"), config.get("evolution")
        scored = int(trials["steps"]) - int(trials["score_from_step"])
        return cls(int(trials["count"]), scored, int(evolution["population"]))


def check_rows(
    rows: Sequence[Mapping[str, float]], where: Callable[[int], str], limits: HistoryLimits
) -> Optional[str]:
    """Why rows of a history (of :func:`read_history`, or a checkpoint's) hold what no run
    of ``limits`` writes, or None if they do not. ``where(i)`` names row ``i`` (a file's
    line, a checkpoint's row).

    Refused: a fitness or grasp fraction outside [0, 1]; a generation's worst above its
    mean or its mean above its best; a count of trials outside [0, trials], or more held
    than grasped; a grasp run outside [0, scored steps]; a negative closest approach; an
    evaluation count that is not a whole number, falls, or exceeds a population per
    generation done; a wall time that is negative or falls (both are cumulative). A count
    not measured (NaN) passes."""
    trials, scored_steps = limits.trials, limits.scored_steps
    most = {
        "best_grasped_trials": trials,
        "best_held_trials": trials,
        "best_longest_grasp_run": scored_steps,
    }
    before: Mapping[str, float] = {}
    for i, row in enumerate(rows):
        bad = [
            (name, "[0, 1]")
            for name in _FRACTIONS
            if name in row and not -_ROUNDING <= row[name] <= 1.0 + _ROUNDING
        ]
        bad += [
            (name, f"[0, {top}]")
            for name, top in most.items()
            if name in row and not math.isnan(row[name]) and not 0 <= row[name] <= top
        ]
        if row.get("best_held_trials", 0) > row.get("best_grasped_trials", trials):
            grasped = row["best_grasped_trials"]
            bad.append(("best_held_trials", f"at most best_grasped_trials ({grasped!r})"))
        if row.get("best_min_distance_m", 0) < 0:
            bad.append(("best_min_distance_m", ">= 0"))
        for low, high in (("worst", "mean"), ("mean", "best")):
            if low in row and high in row and row[low] > row[high] + _ROUNDING:
                bad.append((low, f"at most {high} ({row[high]!r})"))
        evaluations = row.get("evaluations")
        if evaluations is not None and not float(evaluations).is_integer():
            bad.append(("evaluations", "a whole number"))
        elif evaluations is not None and evaluations > limits.population * (i + 1):
            top = limits.population * (i + 1)
            bad.append(("evaluations", f"at most {top} ({limits.population} a generation)"))
        for name in ("evaluations", "wall_s"):
            if name in row and row[name] < before.get(name, 0):
                low = f"the row before's {before[name]!r}" if before else "0"
                bad.append((name, f"at least {low} (it is cumulative)"))
        if bad:
            name, allowed = bad[0]
            # The run's sizes bound its counts; the other columns' bounds are evolve's own.
            run = (
                f"a run of {trials} trials of {scored_steps} scored steps"
                if name in most
                else f"a run of {limits.population} genomes a generation"
                if name == "evaluations"
                else "evolve"
            )
            return f"{where(i)}: {name} is {row[name]!r}, where {run} writes {allowed}"
        before = row
    return None


def _number(name: str, text: str) -> float:
    if name in INT_COLUMNS:
        try:
            return int(text)
        except ValueError:  # "nan": not measured
            pass
    return float(text)


def trial_metrics(
    details: Mapping[str, npt.NDArray[Any]], row: int, scored_steps: int
) -> tuple[float, ...]:
    """The BEST_TRIAL_COLUMNS of genome ``row`` of an ``evaluate_trials`` result."""
    steps = np.asarray(details["grasp_steps"][row], dtype=np.float64)
    return (
        float(steps.sum() / (steps.size * scored_steps)),
        float(np.count_nonzero(steps > 0)),
        float(np.count_nonzero(np.asarray(details["held"][row], dtype=bool))),
        float(np.asarray(details["longest_grasp_run"][row], dtype=np.float64).max()),
        float(np.asarray(details["min_distance_m"][row], dtype=np.float64).min()),
    )


def current_layout(history: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """A checkpoint's history in HISTORY_COLUMNS: one of the first layout (before the
    ADDED_COLUMNS) gets those columns as NaN; any other shape is left for the caller to
    refuse."""
    if history.ndim != 2 or history.shape[1] != len(FIRST_LAYOUT):
        return history
    out = np.full((history.shape[0], len(HISTORY_COLUMNS)), np.nan)
    for j, name in enumerate(FIRST_LAYOUT):
        out[:, COLUMN[name]] = history[:, j]
    return out
