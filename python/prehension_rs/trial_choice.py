"""Which trial of a genome to look at: its per-trial table and a trial picked by name
(``prehension-rs replay RUN_DIR --trial best``).

The rows are :func:`prehension_rs.demo.trial_table`'s (one evaluation of the trials and
the strategy class of each from its trace), with the trial's starting posture and its
share of F added. A trial's own score, ``trial_f``, is on a 0..1 scale (1: grasped in every
scored step); its share of F is ``trial_f`` divided by the number of trials, and the
shares sum to F (eq. 3).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Optional, Union

import numpy as np
import numpy.typing as npt

from prehension_rs._native import Config, Evaluator
from prehension_rs.config import ConfigSource
from prehension_rs.errors import TrialDivergedError

__all__ = [
    "TRIAL_NAMES",
    "TRIAL_TABLE_COLUMNS",
    "format_trial_rows",
    "parse_trial",
    "pick_trial",
    "trial_rows",
]

#: The trials ``--trial`` can name: ``best`` the held trial with the highest score (else the
#: trial with the highest score), ``worst`` the lowest-scoring trial among the ones not held
#: (else among all), ``first-failed`` the first trial not held (none if all held). The first
#: of equals in each case.
TRIAL_NAMES: tuple[str, ...] = ("best", "worst", "first-failed")

#: The columns of :func:`trial_rows`, with their headings.
TRIAL_TABLE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("trial", "trial"),
    ("object", "object"),
    ("posture", "posture"),
    ("first_grasp_step", "first grasp"),
    ("grasp_steps", "grasp steps"),
    ("longest_grasp_run", "longest run"),
    ("held", "held"),
    ("lift_cm", "lift cm"),
    ("trial_f", "F of trial (0..1)"),
    ("f_share", "share of F"),
    ("strategy", "strategy"),
)


def parse_trial(text: str) -> Union[int, str]:
    """A ``--trial`` value: a trial index (an integer >= 0) or one of :data:`TRIAL_NAMES`;
    ValueError naming the allowed values otherwise."""
    if text in TRIAL_NAMES:
        return text
    try:
        value = int(text)
    except ValueError:
        raise ValueError(
            f"expected a trial index >= 0 or one of {', '.join(TRIAL_NAMES)}, got {text!r}"
        ) from None
    if value < 0:
        raise ValueError(f"a trial index must be >= 0, got {value}")
    return value


def trial_rows(
    config: ConfigSource, genome: npt.NDArray[np.uint16], threads: Optional[int] = None
) -> list[dict[str, Any]]:
    """The rows of :func:`prehension_rs.demo.trial_table` for ``genome`` under the resolved
    ``config``, each with ``posture`` (the index of its starting posture in
    ``trials.postures_deg``) and ``f_share`` (its share of F, unrounded: the shares sum to
    the genome's F, which ``trial_f``, rounded, would not give exactly).

    TrialDivergedError if a trial's physics blew up within its first two steps."""
    from prehension_rs.demo import trial_table

    evaluator = Evaluator(config, threads)
    out = evaluator.evaluate_trials(np.asarray(genome)[None, :])
    for k in np.flatnonzero(out["diverged"][0]):
        # A trial that blew up at once leaves no trace to measure a strategy from.
        steps = len(evaluator.record(genome, int(k))["time_s"])
        if steps < 2:
            raise TrialDivergedError(
                f"trial {k} diverged after {steps} control step(s) (its physics blew up: "
                "non-finite or runaway state), so there is nothing to tabulate or draw; check "
                "the config's values (--set) for extreme numbers"
            )
    rows = trial_table(config, genome, threads)
    shares = out["fitness"]
    postures = len(Config(config).get("trials.postures_deg"))
    for row in rows:
        row["posture"] = int(row["trial"]) % postures
        row["f_share"] = float(shares[0, int(row["trial"])])
    return rows


def _rank(row: dict[str, Any]) -> tuple[bool, float]:
    return row["held"] == "yes", float(row["trial_f"])


def pick_trial(rows: Sequence[dict[str, Any]], choice: Union[int, str]) -> Optional[int]:
    """The trial ``choice`` names among ``rows`` (of :func:`trial_rows`): an index as given
    (not checked against the rows), or a name of :data:`TRIAL_NAMES`. None when
    ``first-failed`` finds every trial held."""
    if isinstance(choice, int):
        return choice
    if choice == "first-failed":
        failed = [int(r["trial"]) for r in rows if r["held"] != "yes"]
        return failed[0] if failed else None
    ranks = [_rank(r) for r in rows]
    wanted = max(ranks) if choice == "best" else min(ranks)
    return int(rows[ranks.index(wanted)]["trial"])


def format_trial_rows(rows: Sequence[dict[str, Any]], *, mark: Optional[int] = None) -> str:
    """``rows`` of :func:`trial_rows` as an aligned plain-text table; the row of trial
    ``mark`` (the one replayed) ends with ``<- replayed``."""
    heads = [head for _, head in TRIAL_TABLE_COLUMNS]
    cells = [[_cell(key, row[key]) for key, _ in TRIAL_TABLE_COLUMNS] for row in rows]
    widths = [max(len(h), *(len(c[j]) for c in cells)) for j, h in enumerate(heads)]
    last = len(heads) - 1

    def line(values: Sequence[str]) -> str:
        left = "  ".join(v.rjust(w) for v, w in zip(values[:last], widths))
        return f"{left}  {values[last]}"

    lines = [line(heads)]
    for row, cell in zip(rows, cells):
        text = line(cell)
        if mark is not None and int(row["trial"]) == mark:
            text += "  <- replayed"
        lines.append(text)
    return "\n".join(lines)


def _cell(key: str, value: Any) -> str:
    return f"{float(value):.5f}" if key == "f_share" else str(value)
