"""The evolved champion that ships with the package, replayed (``prehension-rs demo``).

The champion is the best genome of the project's campaign (``results/paper``, replication
0), with the config it evolved under, resolved by this version: ``champion/genome.npy`` (381
uint16 genes) and ``champion/config.toml``. Re-evaluated from its genes it scores
F = 0.99919 and holds both objects in all 18 trials (README, Results).
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from importlib import resources
from typing import Any, Optional

import numpy as np
import numpy.typing as npt

from prehension_rs._native import Config, Evaluator
from prehension_rs.analysis import trial_objects
from prehension_rs.config import ConfigSource

__all__ = ["TRIAL_COLUMNS", "Champion", "champion", "format_table", "trial_table"]


@dataclass(frozen=True)
class Champion:
    """A genome and the config it is evaluated under."""

    config: Config
    genome: npt.NDArray[np.uint16]


def champion() -> Champion:
    """The champion shipped in the package."""
    folder = resources.files("prehension_rs").joinpath("champion")
    config = folder.joinpath("config.toml").read_text("utf-8")
    genome = np.load(io.BytesIO(folder.joinpath("genome.npy").read_bytes()), allow_pickle=False)
    return Champion(config=Config(config), genome=np.asarray(genome, dtype=np.uint16))


#: The columns of :func:`trial_table`, with their headings.
TRIAL_COLUMNS: tuple[tuple[str, str], ...] = (
    ("trial", "trial"),
    ("object", "object"),
    ("first_grasp_step", "first grasp"),
    ("grasp_steps", "grasp steps"),
    ("longest_grasp_run", "longest run"),
    ("held", "held"),
    ("lift_cm", "lift cm"),
    ("trial_f", "F of trial"),
    ("strategy", "strategy"),
)


def trial_table(
    config: ConfigSource, genome: npt.NDArray[np.uint16], threads: Optional[int] = None
) -> list[dict[str, Any]]:
    """One row per trial of ``genome`` under ``config`` (resolved TOML text), from one
    evaluation of its trials: the object, the first grasp step (-1: never), the grasp steps
    among the scored ones, the longest run of them, whether the object was held (a run of
    at least ``HELD_MIN_RUN_STEPS`` and grasped at the end), the object's bottom above the
    table at the end (cm), the trial's fitness scaled so that a perfect trial is 1, and the
    strategy class of :func:`~prehension_rs.behaviour.strategy` from the trial's trace."""
    from prehension_rs.behaviour import record_behaviour

    out = Evaluator(config, threads).evaluate_trials(np.asarray(genome)[None, :])
    strategies = [row["strategy"] for row in record_behaviour(config, genome, threads=threads)]
    objects = trial_objects(config)
    n = len(objects)
    trials = Config(config).get("trials")
    scored = int(trials["steps"]) - int(trials["score_from_step"])
    rows = []
    for i in range(n):
        rows.append(
            {
                "trial": i,
                "object": objects[i]["name"],
                "first_grasp_step": int(out["first_grasp_step"][0, i]),
                "grasp_steps": f"{int(out['grasp_steps'][0, i])}/{scored}",
                "longest_grasp_run": int(out["longest_grasp_run"][0, i]),
                "held": "yes" if bool(out["held"][0, i]) else "no",
                "lift_cm": round(100.0 * float(out["final_height_m"][0, i]), 1),
                "trial_f": round(n * float(out["fitness"][0, i]), 4),
                "strategy": strategies[i],
            }
        )
    return rows


def format_table(rows: list[dict[str, Any]]) -> str:
    """``rows`` of :func:`trial_table` as an aligned plain-text table."""
    heads = [head for _, head in TRIAL_COLUMNS]
    cells = [[str(row[key]) for key, _ in TRIAL_COLUMNS] for row in rows]
    widths = [max(len(h), *(len(c[j]) for c in cells)) for j, h in enumerate(heads)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(heads[:-1], widths)) + "  " + heads[-1]]
    lines += [
        "  ".join(c.rjust(w) for c, w in zip(cell[:-1], widths)) + "  " + cell[-1] for cell in cells
    ]
    return "\n".join(lines)
