"""Recording a genome's trials and measuring each (one ``Evaluator.record`` per trial)."""

from __future__ import annotations

from typing import Any, Optional

import numpy.typing as npt

from prehension_rs._native import Evaluator
from prehension_rs.behaviour.geometry import trial_geometry
from prehension_rs.behaviour.metrics import trial_behaviour
from prehension_rs.config import ConfigSource

__all__ = ["record_behaviour"]


def record_behaviour(
    config: ConfigSource,
    genome: npt.NDArray[Any],
    *,
    threads: Optional[int] = None,
) -> list[dict[str, Any]]:
    """:func:`trial_behaviour` of every trial of ``genome`` under the resolved ``config``
    (one ``Evaluator.record`` per trial), each with its ``trial`` and ``object`` name."""
    evaluator = Evaluator(config, threads)
    rows = []
    for trial in range(evaluator.n_trials):
        geo = trial_geometry(config, trial)
        row = {"trial": trial, "object": str(geo.object["name"])}
        row.update(trial_behaviour(evaluator.record(genome, trial), geo))
        rows.append(row)
    return rows
