"""The contract of ``prehension_rs._native`` (see ``_native.pyi``), as the Python side uses it."""

from __future__ import annotations

import math
import os
import re

import numpy as np
import pytest

from conftest import tiny_config
from prehension_rs import (
    Config,
    ConfigError,
    Evaluator,
    GenomeError,
    PrehensionError,
    hill_muscle_force,
    model_info,
)
from prehension_rs._native import HELD_MIN_RUN_STEPS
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
    doc = loads(Config().to_toml())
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
    assert loads(Config().to_toml()) == doc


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


def test_hill_muscle_force_broadcasts_like_numpy() -> None:
    """Shapes of different ranks broadcast as numpy's do, element for element; shapes that
    do not broadcast are a one-line ValueError naming all four."""
    activation = np.linspace(0.0, 1.0, 15).reshape(3, 1, 5)
    lengths = np.array([[1.3], [2.0], [2.5], [3.7]])
    got = hill_muscle_force(activation, lengths, np.float64(0.2), 300.0)
    assert got.shape == (3, 4, 5)
    a, x = np.broadcast_arrays(activation, lengths)
    for i in np.ndindex(got.shape):
        assert got[i] == pytest.approx(eq1(a[i], x[i], 0.2, 300.0), rel=1e-12)
    assert hill_muscle_force(np.zeros(0), 2.5, 0.0, np.ones(1)).shape == (0,)
    message = "operands could not be broadcast together with shapes (2, 1) (3, 3) () ()"
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        hill_muscle_force(np.zeros((2, 1)), np.zeros((3, 3)), 0.0, 300.0)


def test_model_info_counts() -> None:
    info = model_info(Config().to_toml())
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
    keys = ("fitness", "reach", "grasp_steps", "longest_grasp_run", "grasped_at_end", "held")
    for key in (*keys, "min_distance_m", "final_height_m", "fell", "diverged"):
        assert details[key].shape == (4, 2), key
    np.testing.assert_allclose(details["fitness"].sum(axis=1), details["total"], rtol=1e-12)
    assert np.all(details["grasp_steps"] >= 0)
    assert np.all(details["grasp_steps"] <= 20)  # steps - score_from_step in the tiny config


def longest_run(grasp: np.ndarray) -> int:
    """The longest run of True in ``grasp``, by hand."""
    best = run = 0
    for g in grasp:
        run = run + 1 if g else 0
        best = max(best, run)
    return best


def test_longest_run_by_hand() -> None:
    assert longest_run(np.array([], dtype=bool)) == 0
    assert longest_run(np.array([1, 1, 0, 1, 1, 1, 0], dtype=bool)) == 3


def test_evaluate_trials_has_the_hold_metrics_of_the_recorded_trials(
    population: np.ndarray,
) -> None:
    """``longest_grasp_run``, ``grasped_at_end``, ``held`` and ``min_distance_m`` are those
    of each recorded trial's ``grasp`` (scored steps) and ``distance_m`` (all steps)."""
    assert HELD_MIN_RUN_STEPS == 100
    evaluator = Evaluator(TINY, threads=2)
    details = evaluator.evaluate_trials(population)
    dtypes = {
        "longest_grasp_run": np.int64,
        "grasped_at_end": np.bool_,
        "held": np.bool_,
        "min_distance_m": np.float64,
    }
    for key, dtype in dtypes.items():
        assert details[key].shape == (4, 2) and details[key].dtype == dtype, key
    np.testing.assert_array_equal(
        details["held"],
        (details["longest_grasp_run"] >= HELD_MIN_RUN_STEPS) & details["grasped_at_end"],
    )
    for k in range(4):
        for t in range(2):
            trace = evaluator.record(population[k], t)
            scored = trace["grasp"][20:]  # score_from_step in the tiny config
            assert details["longest_grasp_run"][k, t] == longest_run(scored)
            assert details["grasped_at_end"][k, t] == trace["grasp"][-1]
            assert details["min_distance_m"][k, t] == trace["distance_m"].min()
    # The hand moves: the closest approach is not the distance at the end.
    assert np.all(details["min_distance_m"] > 0.0)
    assert np.any(
        details["min_distance_m"][:, 0]
        < [evaluator.record(g, 0)["distance_m"][-1] for g in population]
    )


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


def test_genome_errors_say_what_was_expected(population: np.ndarray) -> None:
    evaluator = Evaluator(TINY, threads=1)
    expected = r"uint16 genes or float64 parameters of shape \(n, 381\)"
    with pytest.raises(GenomeError, match=rf"{expected}.*got dtype int32"):
        evaluator.evaluate(population.astype(np.int32))
    with pytest.raises(GenomeError, match=rf"{expected}.*got shape \(4, 380\)"):
        evaluator.evaluate(population[:, :-1])
    with pytest.raises(GenomeError, match=r"got shape \(381,\)"):
        evaluator.evaluate(population[0])
    with pytest.raises(GenomeError, match=r"got shape \(0, 381\)"):
        evaluator.evaluate(np.zeros((0, 381), dtype=np.float64))
    with pytest.raises(GenomeError, match=r"numpy array.*got a list"):
        evaluator.evaluate(population.tolist())
    params = evaluator.decode(population)
    params[2, 5] = np.inf
    with pytest.raises(GenomeError, match=r"genome 2: parameter 5.*must be finite"):
        evaluator.evaluate(params)
    params[2, 5] = 0.0
    params[1, -1] = 1.5  # the last parameter is a time constant, in [0, 1]
    with pytest.raises(GenomeError, match=r"genome 1.*time constant"):
        evaluator.evaluate_trials(params)


def test_evaluate_accepts_parameters_and_any_memory_layout(population: np.ndarray) -> None:
    evaluator = Evaluator(TINY, threads=2)
    fitness = evaluator.evaluate(population)
    np.testing.assert_array_equal(evaluator.evaluate(evaluator.decode(population)), fitness)
    np.testing.assert_array_equal(evaluator.evaluate(np.asfortranarray(population)), fitness)
    np.testing.assert_array_equal(evaluator.evaluate(population[::-1]), fitness[::-1])
    np.testing.assert_array_equal(evaluator.evaluate(population[1:2]), fitness[1:2])


def test_decode_and_encode(population: np.ndarray) -> None:
    evaluator = Evaluator(TINY, threads=1)
    extremes = np.array([[0] * 381, [65535] * 381], dtype=np.uint16)
    low, high = evaluator.decode(extremes)
    # 366 weights and 7 biases in [-10, 10], then 8 time constants in [0, 1] (SPEC.md 5).
    np.testing.assert_array_equal(low, [-10.0] * 373 + [0.0] * 8)
    np.testing.assert_array_equal(high, [10.0] * 373 + [1.0] * 8)
    params = evaluator.decode(population)
    assert params.shape == (4, 381) and params.dtype == np.float64
    genes = evaluator.encode(params)
    assert genes.dtype == np.uint16
    np.testing.assert_array_equal(genes, population)
    np.testing.assert_array_equal(evaluator.decode(population[3]), params[3])
    np.testing.assert_array_equal(evaluator.encode(np.full((1, 381), 99.0)), extremes[1:])
    with pytest.raises(GenomeError, match="decode expects uint16"):
        evaluator.decode(params)
    with pytest.raises(GenomeError, match="encode expects float64"):
        evaluator.encode(population)
    with pytest.raises(GenomeError, match="finite"):
        evaluator.encode(np.full((1, 381), np.nan))


def test_record_is_one_trial_step_by_step(population: np.ndarray) -> None:
    evaluator = Evaluator(TINY, threads=1)
    trace = evaluator.record(population[0], 1)
    steps = 40
    shapes = {
        "time_s": (steps,),
        "joint_angles": (steps, 27),
        "link_poses": (steps, 27, 7),
        "object_pose": (steps, 7),
        "sensors": (steps, 21),
        "motors": (steps, 16),
        "contacts": (steps, 6),
        "table_contacts": (steps, 6),
        "object_contacts": (steps, 6),
        "object_table": (steps,),
        "distance_m": (steps,),
        "grasp": (steps,),
    }
    arrays = {k: v.shape for k, v in trace.items() if k not in ("link_names", "outcome")}
    assert arrays == shapes
    assert trace["grasp"].dtype == np.bool_
    assert trace["object_table"].dtype == np.bool_
    # The table's and the object's points are part of all the points (the torso's are the rest).
    assert np.all(trace["table_contacts"] + trace["object_contacts"] <= trace["contacts"])
    assert len(trace["link_names"]) == 27
    assert trace["link_names"] == [d["name"] for d in model_info(TINY)["dofs"]]
    np.testing.assert_allclose(trace["time_s"], 0.01 * np.arange(1, steps + 1), rtol=1e-12)
    assert np.all(np.abs(trace["sensors"][:, :7]) <= 1.0)  # arm proprioception in [-1, 1]
    # The recorded trial is the evaluated one: its reach term and grasp count match.
    details = evaluator.evaluate_trials(population[:1])
    scored = slice(20, steps)  # score_from_step in the tiny config
    reach = (1.0 / (1.0 + 0.25 * 100.0 * trace["distance_m"][scored])).sum()
    assert reach == pytest.approx(details["reach"][0, 1], rel=1e-12)
    assert trace["grasp"][scored].sum() == details["grasp_steps"][0, 1]
    # ...and its outcome is the evaluated trial's, bit for bit (issue 14).
    for key, value in trace["outcome"].items():
        assert np.asarray(value).tobytes() == np.asarray(details[key][0, 1]).tobytes(), key
    # Genes or their decoded parameters: the same trial.
    again = evaluator.record(evaluator.decode(population[0]), 1)
    np.testing.assert_array_equal(again["joint_angles"], trace["joint_angles"])


def test_record_errors(population: np.ndarray) -> None:
    evaluator = Evaluator(TINY, threads=1)
    for trial in (2, -1):
        with pytest.raises(GenomeError, match=r"trial = -?\d: must be in \[0, 2\)"):
            evaluator.record(population[0], trial)
    with pytest.raises(GenomeError, match=r"shape \(381,\)"):
        evaluator.record(population[:1], 0)


def test_bench_counts_control_steps(population: np.ndarray) -> None:
    result = Evaluator(TINY, threads=1).bench(population[:2], 3)
    assert result["control_steps"] == 3 * 2 * 2 * 40
    assert result["seconds"] > 0
    with pytest.raises(GenomeError, match="repeats = 0"):
        Evaluator(TINY, threads=1).bench(population, 0)


@pytest.mark.parametrize("threads", [0, -2])
def test_threads_must_be_positive(threads: int) -> None:
    with pytest.raises(ConfigError, match=f"threads = {threads}"):
        Evaluator(TINY, threads=threads)


def test_evaluator_config_errors() -> None:
    with pytest.raises(ConfigError, match=r"trials\.count"):
        Evaluator(dumps({"trials": {"count": 0}}))
    with pytest.raises(ConfigError, match="nope"):
        Evaluator(dumps({"trials": {"nope": 1}}))


def test_evaluate_releases_the_gil(population: np.ndarray) -> None:
    import threading
    import time

    evaluator = Evaluator(TINY, threads=1)
    big = np.repeat(population, 3, axis=0)
    worker = threading.Thread(target=evaluator.evaluate, args=(big,))
    ticks = 0
    worker.start()
    started = time.perf_counter()
    while worker.is_alive():
        time.sleep(0.001)
        ticks += 1
    elapsed = time.perf_counter() - started
    worker.join()
    # Holding the GIL would leave this thread one or two turns in the whole evaluation.
    assert elapsed > 0.05, elapsed
    assert ticks >= 10, (ticks, elapsed)


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")
def test_an_evaluator_refuses_to_run_after_a_fork(population: np.ndarray) -> None:
    evaluator = Evaluator(TINY, threads=2)
    evaluator.evaluate(population[:1])  # start the pool's threads
    pid = os.fork()
    if pid == 0:  # the child: the pool's threads are gone, the call must not hang
        try:
            evaluator.evaluate(population[:1])
        except PrehensionError as exc:
            os._exit(0 if "another process" in str(exc) else 3)
        except BaseException:
            os._exit(4)
        os._exit(5)
    _, status = os.waitpid(pid, 0)
    assert os.WEXITSTATUS(status) == 0


def test_model_info_describes_the_body() -> None:
    info = model_info(Config().to_toml())
    dofs = info["dofs"]
    kinds = [d["kind"] for d in dofs]
    assert (kinds.count("arm"), kinds.count("finger"), kinds.count("thumb")) == (7, 16, 4)
    # SPEC.md section 2: joints A..G, in order.
    arm = [(d["lo_deg"], d["hi_deg"]) for d in dofs[:7]]
    spec = [(-140, 60), (-90, 90), (-60, 90), (-170, 0), (-90, 90), (-30, 30), (-90, 90)]
    np.testing.assert_allclose(arm, spec, rtol=0, atol=1e-9)
    assert len({d["name"] for d in dofs}) == 27
    masses = [s["mass_kg"] for s in info["segments"]]
    assert all(m > 0 for m in masses)
    assert sum(masses) == pytest.approx(info["total_mass_kg"], rel=1e-12)
    assert info["total_mass_kg"] == pytest.approx(0.52047, rel=1e-9)
    assert {s["name"] for s in info["segments"]} <= {d["name"] for d in dofs}


def test_hill_muscle_force_reads_the_config_and_checks_shapes() -> None:
    still = hill_muscle_force(0.5, 3.0, 0.0, 300.0)
    no_viscosity = "[muscle]\nviscosity = 0.0\n"
    no_v = float(hill_muscle_force(0.5, 3.0, 2.0, 300.0, no_viscosity))
    assert no_v == pytest.approx(float(still), rel=0, abs=0)  # exactly
    assert float(hill_muscle_force(0.5, 3.0, 2.0, 300.0)) == pytest.approx(float(still) + 1.8)
    t_max = np.array([200.0, 300.0, 3000.0])
    np.testing.assert_allclose(
        hill_muscle_force(1.0, 2.5, 0.0, t_max), [eq1(1.0, 2.5, 0.0, t) for t in t_max]
    )
    with pytest.raises(ValueError, match="broadcast"):
        hill_muscle_force(np.zeros(2), np.zeros(3), 0.0, 300.0)
    with pytest.raises(ConfigError, match="muscle"):
        hill_muscle_force(0.5, 3.0, 0.0, 300.0, "[muscle]\nbogus = 1\n")
