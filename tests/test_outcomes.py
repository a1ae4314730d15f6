"""Issue 14, item 1: ``evaluate`` returns what it computed. ``evaluate_trials`` with bounds
is exact early termination with every trial's outcome, and one ``evaluate_conditions`` call
evaluates a grid of conditions on one pool, bit for bit what one Evaluator per condition
gives."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import tiny_config
from prehension_rs import Config, Evaluator
from prehension_rs._toml import dumps

FIELDS = (
    "fitness",
    "reach",
    "grasp_steps",
    "longest_grasp_run",
    "first_grasp_step",
    "grasped_at_end",
    "held",
    "min_distance_m",
    "final_height_m",
    "fell",
    "diverged",
    "total",
)


def _config(**trials: object) -> str:
    doc = tiny_config()
    doc["trials"].update(trials)  # type: ignore[arg-type]
    return dumps(doc)


@pytest.fixture(scope="module")
def genes() -> np.ndarray:
    n = Evaluator(_config(), 1).n_params
    return np.random.default_rng(14).integers(0, 1 << 16, (5, n), dtype=np.uint16)


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    for key in FIELDS:
        x, y = np.asarray(a[key]), np.asarray(b[key])
        assert x.dtype == y.dtype and x.shape == y.shape, key
        assert x.tobytes() == y.tobytes(), key


def test_first_grasp_step_is_minus_one_without_a_grasp(genes: np.ndarray) -> None:
    d = Evaluator(_config(), 2).evaluate_trials(genes)
    assert d["first_grasp_step"].dtype == np.int64
    never = d["first_grasp_step"] == -1
    assert (d["grasp_steps"][never] == 0).all()
    assert (d["first_grasp_step"][~never] >= 0).all()


def test_trials_with_bounds_stop_exactly_and_keep_the_others_bit_for_bit(
    genes: np.ndarray,
) -> None:
    config = _config(grasp_weight=0)
    evaluator = Evaluator(config, 2)
    plain = evaluator.evaluate_trials(genes)
    # A bound between the genomes' fitness: some stop, some do not.
    bound = float(np.median(plain["total"]))
    d = evaluator.evaluate_trials(genes, bounds=[bound] * len(genes))
    stopped = d["stopped"]
    assert stopped.any() and not stopped.all()
    # A stopped genome's total is an upper bound below the bound: its fitness cannot reach it.
    assert (plain["total"][stopped] <= d["total"][stopped]).all()
    assert (d["total"][stopped] < bound).all()
    assert d["total"][~stopped].tobytes() == plain["total"][~stopped].tobytes()
    for key in FIELDS:
        assert d[key][~stopped].tobytes() == plain[key][~stopped].tobytes(), key
    # No bound: the plain evaluation, bit for bit.
    none = evaluator.evaluate_trials(genes, bounds=[float("-inf")] * len(genes))
    _same(none, plain)
    assert not none["stopped"].any()


def test_one_call_evaluates_a_grid_of_conditions_bit_for_bit(genes: np.ndarray) -> None:
    doc = tiny_config()
    conditions = []
    for x in (0.26, 0.30):
        for obj in ("sphere", "cylinder"):
            c = {**doc, "scene": {"object_xy_m": [x, 0.02]}}
            c["trials"] = {**doc["trials"], "objects": [obj]}
            conditions.append(Config(c).to_toml())
    evaluator = Evaluator(conditions[0], 2)
    got = evaluator.evaluate_conditions(conditions, genes)
    assert len(got) == len(conditions)
    for config, result in zip(conditions, got):
        _same(result, Evaluator(config, 1).evaluate_trials(genes))
    # Conditions with other trial counts, and none at all.
    three = Config(_config(count=3)).to_toml()
    (result,) = evaluator.evaluate_conditions([three], genes)
    assert result["fitness"].shape == (5, 3)
    assert evaluator.evaluate_conditions([], genes) == []


def test_a_condition_with_another_network_is_refused(genes: np.ndarray) -> None:
    from prehension_rs import ConfigError

    doc = tiny_config()
    other = Config({**doc, "network": {"internal": 4}}).to_toml()
    with pytest.raises(ConfigError, match="condition 0"):
        Evaluator(_config(), 1).evaluate_conditions([other], genes)
