"""The contract of ``prehension_rs._native`` (see ``_native.pyi``), as the Python side uses it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import tiny_config
from prehension_rs import (
    ConfigError,
    Evaluator,
    GenomeError,
    PrehensionError,
    default_config_toml,
    hill_muscle_force,
    model_info,
    resolve_config,
)
from prehension_rs._toml import dumps, loads

TINY = dumps(tiny_config())


def eq1(a: float, x: float, v: float, t_max: float) -> float:
    """Eq. 1 by hand with SPEC.md section 3's constants."""
    k_sh, r_l, l_max, b = 3.0, 2.5, 3.7, 0.9
    a_sh = r_l**2 / (l_max - r_l) ** 2
    t_a = a * (t_max - a_sh * t_max * (x - r_l) ** 2 / r_l**2)
    t_p = t_max * (math.exp(k_sh * (x - r_l) / (l_max - r_l)) - 1) / (math.exp(k_sh) - 1)
    return t_a + t_p + b * v


def test_errors_form_one_tree() -> None:
    assert issubclass(ConfigError, PrehensionError)
    assert issubclass(GenomeError, PrehensionError)


def test_default_config_has_the_keys_python_reads() -> None:
    doc = loads(default_config_toml())
    assert set(doc["evolution"]) >= {
        "population",
        "parents",
        "copies_per_parent",
        "mutation_rate",
        "generations",
        "replications",
        "seed",
    }
    assert {"steps", "score_from_step", "count"} <= set(doc["trials"])
    assert loads(resolve_config("")) == doc


@pytest.mark.parametrize("x", [1.3, 2.5, 3.7])
@pytest.mark.parametrize("a", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("v", [-0.4, 0.0, 0.4])
def test_hill_muscle_force_is_eq1(a: float, x: float, v: float) -> None:
    got = hill_muscle_force(a, x, v, 300.0)
    assert float(got) == pytest.approx(eq1(a, x, v, 300.0), rel=1e-9, abs=1e-9)


def test_hill_muscle_force_broadcasts() -> None:
    lengths = np.linspace(1.3, 3.7, 7)
    activations = np.array([[0.0], [1.0]])
    got = hill_muscle_force(activations, lengths, 0.0, 3000.0)
    assert got.shape == (2, 7)
    assert got.dtype == np.float64
    assert got[1, 3] == pytest.approx(eq1(1.0, lengths[3], 0.0, 3000.0))


def test_model_info_counts() -> None:
    info = model_info(default_config_toml())
    assert (info["n_sensors"], info["n_motors"], info["n_params"], info["n_trials"]) == (
        21,
        16,
        381,
        18,
    )


@pytest.fixture(scope="module")
def population() -> np.ndarray:
    rng = np.random.default_rng(0)
    return rng.integers(0, 1 << 16, size=(4, 381), dtype=np.uint16)


def test_evaluate_is_deterministic_across_threads(population: np.ndarray) -> None:
    one, two = Evaluator(TINY, threads=1), Evaluator(TINY, threads=2)
    assert one.n_params == 381
    assert one.n_trials == 2
    assert one.threads == 1
    f1 = one.evaluate(population)
    assert f1.shape == (4,)
    assert f1.dtype == np.float64
    np.testing.assert_array_equal(f1, two.evaluate(population))
    np.testing.assert_array_equal(f1[::-1], one.evaluate(population[::-1].copy()))
    assert np.all((f1 >= 0) & (f1 <= 1))


def test_evaluate_trials_matches_evaluate(population: np.ndarray) -> None:
    evaluator = Evaluator(TINY, threads=1)
    details = evaluator.evaluate_trials(population)
    np.testing.assert_array_equal(details["total"], evaluator.evaluate(population))
    for key in ("fitness", "reach", "grasp_steps", "final_height_m", "fell", "diverged"):
        assert details[key].shape == (4, 2), key
    np.testing.assert_allclose(details["fitness"].sum(axis=1), details["total"], rtol=1e-12)
    assert np.all(details["grasp_steps"] >= 0)
    assert np.all(details["grasp_steps"] <= 20)  # steps - score_from_step in the tiny config


def test_genome_errors(population: np.ndarray) -> None:
    evaluator = Evaluator(TINY, threads=1)
    with pytest.raises(GenomeError):
        evaluator.evaluate(population[:, :-1].copy())
    with pytest.raises(GenomeError):
        evaluator.evaluate(np.zeros((0, 381), dtype=np.uint16))
    with pytest.raises(GenomeError):
        evaluator.evaluate(np.full((1, 381), np.nan))
    with pytest.raises(GenomeError):
        evaluator.evaluate(population.astype(np.int32))
