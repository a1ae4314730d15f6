"""Golden results (issue 14): the fitness and per-trial outcomes of fixed genomes under the
paper's and the quick config, the scripted ceiling, and a short fixed-seed evolution's
history, compared bit for bit with tests/golden/golden.json.

A refactor never changes these; a physics change regenerates them in its own commit that
says why: ``PREHENSION_REGENERATE_GOLDEN=1 python -m pytest tests/test_golden.py``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import TESTS_DIR, tiny_config
from prehension_rs import Evaluator, evolve, load_config
from prehension_rs._native import run_ceiling
from prehension_rs.evolve import read_history

GOLDEN = TESTS_DIR / "golden" / "golden.json"
FIELDS = ("fitness", "grasp_steps", "longest_grasp_run", "held", "min_distance_m", "final_height_m")


def _exact(a: Any) -> Any:
    """Floats as their IEEE bit patterns (hex), so the comparison is bit for bit."""
    arr = np.asarray(a)
    if arr.dtype.kind == "f":
        return [float(x).hex() for x in arr.ravel()]
    return [int(x) for x in arr.ravel()]


def _compute(tmp_path: Path) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for preset in ("paper", "quick"):
        ev = Evaluator(load_config(preset), threads=2)
        genes = np.random.default_rng(2026).integers(0, 1 << 16, (2, ev.n_params), np.uint16)
        d = ev.evaluate_trials(genes)
        out[preset] = {k: _exact(d[k]) for k in FIELDS}
    ceiling = run_ceiling(load_config("paper"))
    out["ceiling"] = {k: _exact(ceiling[k]) for k in FIELDS if k != "min_distance_m"}
    run = tmp_path / "run"
    evolve(tiny_config(generations=3), run, progress=False, threads=2)
    history = read_history(run / "rep_00" / "history.csv")
    out["evolution"] = [
        {k: float(v).hex() for k, v in row.items() if k != "wall_s"} for row in history
    ]
    return out


@pytest.mark.skipif(
    os.environ.get("PREHENSION_FAKE_NATIVE") == "1", reason="the golden file is the real core's"
)
def test_results_are_bit_identical_to_the_golden_file(tmp_path: Path) -> None:
    got = _compute(tmp_path)
    if os.environ.get("PREHENSION_REGENERATE_GOLDEN") == "1":
        GOLDEN.write_text(json.dumps(got, indent=1) + "\n", encoding="utf-8")
    want = json.loads(GOLDEN.read_text(encoding="utf-8"))
    for key in want:
        assert got[key] == want[key], f"{key} differs from tests/golden/golden.json"
