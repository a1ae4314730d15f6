"""The layout of a replication's ``history.csv``: its columns, how a row's best-genome
columns are measured from an evaluation's per-trial outcomes, writing it and reading it back
(also in the first layout, before the best-genome columns existed)."""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any, Union

import numpy as np
import numpy.typing as npt

from prehension_rs._inputs import read_text
from prehension_rs.errors import RunDirError

__all__ = [
    "ADDED_COLUMNS",
    "BEST_TRIAL_COLUMNS",
    "COLUMN",
    "FIRST_LAYOUT",
    "HISTORY_COLUMNS",
    "INT_COLUMNS",
    "check_ranges",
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
    (not measured; ``best_min_distance_m`` may be ``inf``): RunDirError for a row whose
    generation, fitness, grasp fraction, evaluations or wall time is not a finite number,
    or whose generation is not its row's number (0, 1, 2, ...): a damaged file, not one
    ``evolve`` wrote."""
    text = read_text(path, what="history", error=RunDirError)
    with io.StringIO(text, newline="") as handle:
        reader = csv.DictReader(handle)
        missing = [name for name in ADDED_COLUMNS if name not in (reader.fieldnames or ())]
        rows: list[dict[str, float]] = []
        for line, row in enumerate(reader, start=2):
            parsed: dict[str, float] = {k: _number(k, v) for k, v in row.items()}
            for name in FIRST_LAYOUT:
                if name in parsed and not math.isfinite(parsed[name]):
                    raise RunDirError(
                        f"{os.fspath(path)!r} line {line}: {name} is {row[name]!r}, not a "
                        "finite number: not a history.csv as evolve writes it"
                    )
            if "generation" in parsed and parsed["generation"] != len(rows):
                raise RunDirError(
                    f"{os.fspath(path)!r} line {line}: generation {row['generation']}, where "
                    f"evolve writes {len(rows)}: generations duplicated, missing or out of "
                    "order, not a history.csv as evolve writes it"
                )
            parsed.update((name, float("nan")) for name in missing)
            rows.append(parsed)
        return rows


#: Columns that are fractions of the most a genome can score: F (eq. 3) and the share of
#: scored steps grasped. A little over 1 is the rounding of a sum.
_FRACTIONS = ("best", "mean", "worst", "best_grasp_fraction")
_ROUNDING = 1e-9


def check_ranges(
    rows: Sequence[Mapping[str, float]],
    path: Union[str, os.PathLike[str]],
    *,
    trials: int,
    scored_steps: int,
) -> None:
    """RunDirError for a row of :func:`read_history` with a value no evaluation of
    ``trials`` trials of ``scored_steps`` scored steps gives: a fitness or grasp fraction
    outside [0, 1], a count of trials outside [0, trials] (held more than grasped), a grasp
    run outside [0, scored_steps]. A count not measured (NaN) passes."""
    most = {
        "best_grasped_trials": trials,
        "best_held_trials": trials,
        "best_longest_grasp_run": scored_steps,
    }
    for line, row in enumerate(rows, start=2):
        bad = [
            (name, 0.0, 1.0)
            for name in _FRACTIONS
            if name in row and not -_ROUNDING <= row[name] <= 1.0 + _ROUNDING
        ]
        bad += [
            (name, 0, top)
            for name, top in most.items()
            if name in row and not math.isnan(row[name]) and not 0 <= row[name] <= top
        ]
        if not bad and row.get("best_held_trials", 0) > row.get("best_grasped_trials", trials):
            bad = [("best_held_trials", 0, row["best_grasped_trials"])]
        if bad:
            name, low, high = bad[0]
            raise RunDirError(
                f"{os.fspath(path)!r} line {line}: {name} is {row[name]!r}, outside "
                f"[{low}, {high}]: not a history.csv of a run of {trials} trials of "
                f"{scored_steps} scored steps"
            )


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
