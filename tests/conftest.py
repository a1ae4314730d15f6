"""Shared fixtures. ``PREHENSION_FAKE_NATIVE=1`` swaps in tests/fake_native.py (dev aid)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

TESTS_DIR = Path(__file__).resolve().parent

if os.environ.get("PREHENSION_FAKE_NATIVE") == "1":
    sys.path.insert(0, str(TESTS_DIR))
    import fake_native

    sys.modules["prehension_rs._native"] = fake_native


def tiny_config(**evolution: int) -> dict[str, dict[str, int]]:
    """A config small enough for tests: 2 short trials, 10 genomes, 4 generations."""
    evo = {
        "population": 10,
        "parents": 2,
        "copies_per_parent": 5,
        "generations": 4,
        "replications": 1,
        "seed": 7,
    }
    evo.update(evolution)
    return {"trials": {"count": 2, "steps": 40, "score_from_step": 20}, "evolution": evo}


@pytest.fixture
def tiny() -> dict[str, dict[str, int]]:
    return tiny_config()
