"""The scripted ceiling as a table (``prehension-rs script``): one row per trial of what
``run_ceiling`` returns, printed as text and written as CSV.

A trial's own score, ``trial_f``, is on a 0..1 scale (1: grasped in every scored step);
``f_share`` is its share of eq. 3's F (the score divided by the number of trials).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from prehension_rs.analysis import trial_kind

__all__ = ["CEILING_COLUMNS", "ceiling_csv", "ceiling_rows", "format_ceiling"]

#: The CSV's columns, in the order of a row of :func:`ceiling_rows`.
CEILING_COLUMNS = (
    "trial",
    "object",
    "first_grasp_step",
    "grasp_steps",
    "longest_grasp_run",
    "held",
    "trial_f",
    "f_share",
)


def ceiling_rows(outcomes: Mapping[str, Any], doc: Mapping[str, Any]) -> list[list[Any]]:
    """One row per trial (:data:`CEILING_COLUMNS`) of ``run_ceiling``'s ``outcomes`` under
    the resolved config ``doc``; a trial never grasped has an empty first grasp step."""
    n = len(outcomes["fitness"])
    rows = []
    for i in range(n):
        first = int(outcomes["first_grasp_step"][i])
        share = float(outcomes["fitness"][i])
        rows.append(
            [
                i,
                trial_kind(doc, i),
                first if first >= 0 else "",
                int(outcomes["grasp_steps"][i]),
                int(outcomes["longest_grasp_run"][i]),
                bool(outcomes["held"][i]),
                share * n,
                share,
            ]
        )
    return rows


def format_ceiling(rows: Sequence[Sequence[Any]], outcomes: Mapping[str, Any]) -> str:
    """The table of ``rows`` as text, ending with F and the trials held (one line each,
    the last without a newline)."""
    lines = [
        f"{'trial':>5} {'object':>9} {'first':>6} {'grasp':>6} {'run':>5} {'held':>5} "
        f"{'F of trial (0..1)':>17} {'share of F':>10}"
    ]
    for r in rows:
        held_text = "yes" if r[5] else "no"
        lines.append(
            f"{r[0]:>5} {r[1]:>9} {r[2]!s:>6} {r[3]:>6} {r[4]:>5} {held_text:>5} {r[6]:>17.4f} "
            f"{r[7]:>10.5f}"
        )
    n = len(outcomes["fitness"])
    total = float(np.sum(outcomes["fitness"]))
    held = int(np.sum(outcomes["held"]))
    lines.append(f"F = {total:.4f} over {n} trials; held in {held}/{n}")
    return "\n".join(lines)


def ceiling_csv(rows: Sequence[Sequence[Any]]) -> str:
    """The rows as CSV text with a header of :data:`CEILING_COLUMNS`."""
    table = io.StringIO(newline="")
    writer = csv.writer(table)
    writer.writerow(CEILING_COLUMNS)
    writer.writerows(rows)
    return table.getvalue()
