"""The truncation GA's operators (SPEC.md section 6), on numpy alone."""

from __future__ import annotations

import json

import numpy as np
import pytest

from prehension_rs.ga import BITS_PER_GENE, TruncationGA, make_rng, mutate, rank

N_PARAMS = 381


class ReevaluatingGA(TruncationGA):
    """The GA with its intact copies' fitness forgotten at each breeding, so that they are
    asked again: the reference for the reuse of parent fitness (a test-only variant)."""

    def _breed(self) -> None:
        super()._breed()
        self.fitness[:] = np.nan


def paper_ga(
    seed: int = 1, replication: int = 0, reuse_parent_fitness: bool = True, **kw: object
) -> TruncationGA:
    args: dict[str, object] = dict(
        population=100, parents=20, copies_per_parent=5, mutation_rate=0.015
    )
    args.update(kw)
    cls = TruncationGA if reuse_parent_fitness else ReevaluatingGA
    return cls(N_PARAMS, rng=make_rng(seed, replication), **args)  # type: ignore[arg-type]


def popcount_fitness(genes: np.ndarray) -> np.ndarray:
    """A deterministic fitness: the fraction of one bits."""
    bits = np.unpackbits(genes.view(np.uint8), axis=1)
    return bits.mean(axis=1)


def flipped_bits(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-position flip indicator, shape (..., 16)."""
    xor = np.bitwise_xor(a, b)
    return (xor[..., None] >> np.arange(BITS_PER_GENE, dtype=np.uint16)) & 1


def test_initial_population_is_random_uint16() -> None:
    ga = paper_ga()
    genes = ga.ask()
    assert genes.shape == (100, N_PARAMS)
    assert genes.dtype == np.uint16
    assert ga.generation == 0
    # 16 random bits per gene: about half of all bits are ones.
    assert abs(popcount_fitness(genes).mean() - 0.5) < 0.01


def test_rank_breaks_ties_by_index() -> None:
    fitness = np.array([0.1, 0.5, 0.5, 0.2, 0.5, 0.1])
    assert rank(fitness).tolist() == [1, 2, 4, 3, 0, 5]


def test_the_20_best_reproduce_with_ties_at_the_cut() -> None:
    ga = paper_ga()
    ga.ask()
    rng = np.random.default_rng(3)
    fitness = rng.integers(0, 8, size=100).astype(np.float64)  # many ties, also at rank 20
    ga.tell(fitness)
    parents_before = ga.population.copy()
    expected = sorted(range(100), key=lambda i: (-fitness[i], i))[:20]

    ga.ask()
    assert ga.generation == 1
    intact_rows = ga.population[::5]
    np.testing.assert_array_equal(intact_rows, parents_before[expected])
    np.testing.assert_array_equal(ga.fitness[::5], fitness[expected])


def test_each_parent_has_exactly_one_intact_copy() -> None:
    ga = paper_ga()
    ga.tell(popcount_fitness(ga.ask()))
    parents = ga.population[ga.ranking()[:20]].copy()
    ga.ask()
    blocks = ga.population.reshape(20, 5, N_PARAMS)
    for parent, block in zip(parents, blocks):
        same = (block == parent).all(axis=1)
        assert same.tolist() == [True, False, False, False, False]
    # Only the mutated copies are sent for evaluation; intact ones keep their fitness.
    assert ga.pending.tolist() == [i for i in range(100) if i % 5]
    assert ga.ask().shape == (80, N_PARAMS)


def test_stop_bound_is_the_last_parents_fitness_and_nothing_below_it_is_selected() -> None:
    ga = paper_ga()
    ga.ask()
    assert ga.stop_bound() == -np.inf  # generation 0: no fitness known yet
    fitness = popcount_fitness(ga.population)
    ga.tell(fitness)
    ga.ask()
    bound = ga.stop_bound()
    assert bound == np.sort(fitness)[::-1][19]  # the 20th best, the weakest parent
    # Mutants just below the bound rank below every parent's intact copy.
    ga.tell(np.full(80, bound - 1e-9))
    assert sorted(ga.ranking()[:20]) == list(range(0, 100, 5))

    again = paper_ga(reuse_parent_fitness=False)  # intact copies re-evaluated: no bound
    again.tell(popcount_fitness(again.ask()))
    again.ask()
    assert again.stop_bound() == -np.inf


def test_mutation_replaces_bits_at_rate_0015_so_flips_at_00075() -> None:
    rng = make_rng(11, 0)
    genes = rng.integers(0, 1 << 16, size=(4000, N_PARAMS), dtype=np.uint16)
    mutated = mutate(genes, 0.015, rng)
    flips = flipped_bits(genes, mutated)
    n_bits = flips.size
    rate = flips.sum() / n_bits
    sigma = np.sqrt(0.0075 * (1 - 0.0075) / n_bits)
    assert abs(rate - 0.0075) < 5 * sigma, rate
    # Every bit position is mutated alike (no bias towards low or high bits).
    per_position = flips.reshape(-1, BITS_PER_GENE).mean(axis=0)
    sigma_pos = np.sqrt(0.0075 / (n_bits / BITS_PER_GENE))
    assert np.all(np.abs(per_position - 0.0075) < 5 * sigma_pos), per_position


def test_mutation_rate_extremes() -> None:
    rng = make_rng(5, 0)
    genes = rng.integers(0, 1 << 16, size=(500, N_PARAMS), dtype=np.uint16)
    np.testing.assert_array_equal(mutate(genes, 0.0, rng), genes)
    everything = flipped_bits(genes, mutate(genes, 1.0, rng)).mean()
    assert abs(everything - 0.5) < 0.005  # replaced by a fresh random bit: flips half the time


def test_genes_stay_uint16_and_input_is_untouched() -> None:
    rng = make_rng(5, 1)
    genes = np.full((3, N_PARAMS), 0xFFFF, dtype=np.uint16)
    out = mutate(genes, 0.5, rng)
    assert out.dtype == np.uint16
    assert (genes == 0xFFFF).all()


def run(ga: TruncationGA, generations: int) -> tuple[list[float], int]:
    best, evaluations = [], 0
    for _ in range(generations):
        genes = ga.ask()
        evaluations += len(genes)
        ga.tell(popcount_fitness(genes))
        best.append(float(ga.fitness.max()))
    return best, evaluations


def test_same_seed_reproduces_a_run() -> None:
    a, b = paper_ga(seed=42), paper_ga(seed=42)
    run(a, 6)
    run(b, 6)
    np.testing.assert_array_equal(a.population, b.population)
    np.testing.assert_array_equal(a.fitness, b.fitness)


@pytest.mark.parametrize(("seed", "replication"), [(43, 0), (42, 1)])
def test_different_seeds_or_replications_differ(seed: int, replication: int) -> None:
    a, b = paper_ga(seed=42), paper_ga(seed=seed, replication=replication)
    assert not np.array_equal(a.ask(), b.ask())


def test_reusing_intact_fitness_gives_the_same_run_as_reevaluating() -> None:
    reuse = paper_ga(seed=9, reuse_parent_fitness=True)
    again = paper_ga(seed=9, reuse_parent_fitness=False)
    best_reuse, evals_reuse = run(reuse, 8)
    best_again, evals_again = run(again, 8)
    assert best_reuse == best_again
    np.testing.assert_array_equal(reuse.population, again.population)
    np.testing.assert_array_equal(reuse.fitness, again.fitness)
    assert evals_reuse == 100 + 7 * 80
    assert evals_again == 8 * 100


def test_best_never_decreases_under_elitism() -> None:
    best, _ = run(paper_ga(seed=3), 15)
    assert all(b1 >= b0 for b0, b1 in zip(best, best[1:]))
    assert best[-1] > best[0]


def test_state_round_trip_continues_exactly() -> None:
    reference = paper_ga(seed=8)
    run(reference, 3)
    state = reference.get_state()
    json.loads(state.rng_state_json)  # plain JSON, no pickle
    expected, _ = run(reference, 4)

    restored = paper_ga(seed=999)  # another stream: everything must come from the state
    restored.set_state(state)
    assert restored.generation == state.generation
    got, _ = run(restored, 4)
    assert got == expected
    np.testing.assert_array_equal(restored.population, reference.population)


def test_ask_is_idempotent_until_told() -> None:
    ga = paper_ga()
    np.testing.assert_array_equal(ga.ask(), ga.ask())
    assert ga.generation == 0


def test_bad_inputs() -> None:
    with pytest.raises(ValueError, match="parents"):
        TruncationGA(
            10,
            population=99,
            parents=20,
            copies_per_parent=5,
            mutation_rate=0.01,
            rng=make_rng(1, 0),
        )
    ga = paper_ga()
    ga.ask()
    with pytest.raises(ValueError, match="expected 100"):
        ga.tell(np.zeros(99))
    with pytest.raises(ValueError, match="finite"):
        ga.tell(np.full(100, np.nan))
    with pytest.raises(ValueError, match="not fully evaluated"):
        ga.best()
    bad = ga.get_state()
    bad.population = bad.population[:, :-1]
    with pytest.raises(ValueError, match="population"):
        paper_ga().set_state(bad)


def test_children_order_their_trials_by_their_parents_weakest_first() -> None:
    ga = paper_ga(population=6, parents=2, copies_per_parent=3)
    ga.ask()
    assert (ga.trial_orders(4) == np.arange(4)).all()  # nothing known yet: trial order
    trials = np.array([[0.1, 0.0, 0.2, 0.0]] * 6)
    trials[1] = [0.3, 0.2, 0.1, 0.05]  # the best genome
    trials[4] = [0.2, 0.2, 0.1, 0.0]  # the second best
    ga.tell(trials.sum(axis=1), trial_fitness=trials)
    assert ga.ranking()[:2].tolist() == [1, 4]
    state = ga.get_state()
    ga.ask()
    assert ga.pending.tolist() == [1, 2, 4, 5]  # 0 and 3 are the intact copies
    # Weakest first, ties by trial index; intact copies keep their own rows.
    assert ga.trial_orders(4).tolist() == [[3, 2, 1, 0]] * 2 + [[3, 2, 0, 1]] * 2
    assert ga.trial_fitness is not None
    assert (ga.trial_fitness[[0, 3]] == trials[[1, 4]]).all()
    # A stopped genome's row (NaN) gives its children trial order.
    ga.trial_fitness[4] = np.nan
    assert ga.trial_orders(4)[2].tolist() == [0, 1, 2, 3]
    # The rows go with the state; a state without them (an old checkpoint) orders nothing.
    again = paper_ga(population=6, parents=2, copies_per_parent=3)
    again.set_state(state)
    again.ask()
    assert again.trial_orders(4).tolist() == [[3, 2, 1, 0]] * 2 + [[3, 2, 0, 1]] * 2
    state.trial_fitness = None
    again.set_state(state)
    again.ask()
    assert (again.trial_orders(4) == np.arange(4)).all()
    with pytest.raises(ValueError, match="trial fitness of shape"):
        again.tell(np.zeros(4), trial_fitness=np.zeros((3, 4)))
