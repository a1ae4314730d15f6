"""The paper's truncation genetic algorithm on 16-bit genes, as an ask/tell optimiser.

SPEC.md section 6: a random initial population; each generation the ``parents`` best
genomes reproduce with ``copies_per_parent`` copies each, the first copy intact and the
others mutated, where every bit of a mutated copy is replaced by a random bit with
probability ``mutation_rate`` (so it flips with half that probability).

Evaluation is deterministic, so an intact copy keeps its parent's fitness and is not sent
for evaluation again: :meth:`TruncationGA.ask` returns only the genomes whose fitness is
unknown. The generator's state is plain data, so a checkpoint restores a run exactly.

Optionally (``evolution.trial_order = "parent_weakest_first"``) the GA also keeps each
genome's per-trial fitness (:attr:`TruncationGA.trial_fitness`), which a child inherits
from its parent as the order of its own trials (:meth:`TruncationGA.trial_orders`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Optional

import numpy as np
import numpy.typing as npt

from prehension_rs._native import max_genomes
from prehension_rs.errors import GAError, a_kind, with_article

__all__ = ["BITS_PER_GENE", "GAState", "TruncationGA", "make_rng", "mutate", "rank"]

#: Each parameter is one uint16 gene (SPEC.md section 6).
BITS_PER_GENE = 16

_BIT_WEIGHTS = (np.uint16(1) << np.arange(BITS_PER_GENE, dtype=np.uint16)).astype(np.uint16)


def make_rng(seed: int, replication: int) -> np.random.Generator:
    """A PCG64 generator for one replication; distinct replications get independent streams.
    GAError unless both are integers >= 0."""
    for name, value in (("seed", seed), ("replication", replication)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise GAError(f"{name} must be an integer >= 0, got {value!r}")
    return np.random.Generator(
        np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(replication,)))
    )


#: The most trials an evaluation has (the config's bound on ``trials.count``).
_MAX_TRIALS = 100_000


def rank(fitness: npt.NDArray[np.float64]) -> npt.NDArray[np.intp]:
    """Indices from best to worst; equal fitness keeps the lower index first (stable sort)."""
    order: npt.NDArray[np.intp] = np.argsort(-np.asarray(fitness, dtype=np.float64), kind="stable")
    return order


def mutate(
    genes: npt.NDArray[np.uint16], rate: float, rng: np.random.Generator
) -> npt.NDArray[np.uint16]:
    """Replace each bit of ``genes`` by a random bit with probability ``rate`` (a new array).

    One draw decides which bits are replaced; a second supplies the new bits, so a replaced
    bit keeps its value half the time.
    """
    given = np.asarray(genes)
    if given.dtype.kind not in "iu" or (
        given.size > 0 and not (given.min() >= 0 and given.max() < 1 << BITS_PER_GENE)
    ):
        raise GAError(
            f"genes must be integers in [0, 65535], got {with_article(given.dtype)} array"
        )
    if (
        isinstance(rate, bool)
        or not isinstance(rate, (int, float, np.integer, np.floating))
        or not 0.0 <= rate <= 1.0
    ):
        raise GAError(f"rate must be a number in [0, 1], got {rate!r}")
    if not isinstance(rng, np.random.Generator):
        raise GAError(f"rng must be a numpy.random.Generator, got {a_kind(rng)}")
    genes = given.astype(np.uint16, copy=False)
    replace = rng.random((*genes.shape, BITS_PER_GENE)) < rate
    mask = (replace * _BIT_WEIGHTS).sum(axis=-1, dtype=np.uint16)
    fresh = rng.integers(0, 1 << BITS_PER_GENE, size=genes.shape, dtype=np.uint16)
    out: npt.NDArray[np.uint16] = (genes & ~mask) | (fresh & mask)
    return out


def _numbers(values: npt.ArrayLike, name: str) -> npt.NDArray[np.float64]:
    """``values`` as float64; GAError if they are not numbers."""
    try:
        return np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise GAError(f"{name} must be numbers, got {values!r:.60}") from None


@dataclass
class GAState:
    """Everything needed to continue a run: arrays plus the generator state as JSON text."""

    population: npt.NDArray[np.uint16]
    fitness: npt.NDArray[np.float64]
    generation: int
    rng_state_json: str
    #: :attr:`TruncationGA.trial_fitness`, or None where the GA keeps none.
    trial_fitness: Optional[npt.NDArray[np.float64]] = None


class TruncationGA:
    """Ask/tell truncation GA (SPEC.md section 6).

    ``ask()`` returns the genomes (rows of ``population``) still lacking a fitness; once the
    whole generation is told, the next ``ask()`` first breeds the next generation.
    ``generation`` is the index of the current population, 0 for the random one.
    """

    def __init__(
        self,
        n_params: int,
        *,
        population: int,
        parents: int,
        copies_per_parent: int,
        mutation_rate: float,
        rng: np.random.Generator,
    ) -> None:
        for name, value in (
            ("n_params", n_params),
            ("population", population),
            ("parents", parents),
            ("copies_per_parent", copies_per_parent),
        ):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise GAError(f"{name} must be an integer, got {value!r}")
        # Python ints from here on: numpy's small integers would wrap in the products below.
        n_params, population, parents, copies_per_parent = (
            int(v) for v in (n_params, population, parents, copies_per_parent)
        )
        if isinstance(mutation_rate, bool) or not isinstance(
            mutation_rate, (int, float, np.integer, np.floating)
        ):
            raise GAError(f"mutation_rate must be a number in [0, 1], got {mutation_rate!r}")
        if not isinstance(rng, np.random.Generator):
            raise GAError(f"rng must be a numpy.random.Generator, got {a_kind(rng)}")
        if n_params <= 0:
            raise GAError(f"n_params must be >= 1, got {n_params}")
        most = max_genomes(int(n_params))
        if population > most:
            raise GAError(
                f"population ({population}) x n_params ({n_params}) is too large: the decoded "
                "parameters of a population may take at most 2 GiB (the core's bound), which "
                f"holds {most} genomes of {n_params} genes"
            )
        if copies_per_parent < 2:  # the config's rule: one intact copy, mutated others
            raise GAError(
                f"copies_per_parent must be >= 2 (an intact copy of each parent and at least "
                f"one mutated), got {copies_per_parent}"
            )
        if parents <= 0 or parents * copies_per_parent != population:
            raise GAError(
                f"population ({population}) must equal parents ({parents}) "
                f"x copies_per_parent ({copies_per_parent})"
            )
        if not 0.0 <= mutation_rate <= 1.0:
            raise GAError(f"mutation_rate must be in [0, 1], got {mutation_rate}")
        self.n_params = n_params
        self.population_size = population
        self.parents = parents
        self.copies_per_parent = copies_per_parent
        self.mutation_rate = mutation_rate
        self.rng = rng
        self.generation = 0
        self.population: npt.NDArray[np.uint16] = rng.integers(
            0, 1 << BITS_PER_GENE, size=(population, n_params), dtype=np.uint16
        )
        self.fitness: npt.NDArray[np.float64] = np.full(population, np.nan)
        #: Per-trial fitness, (population, n_trials), once :meth:`tell` has been given it
        #: (None before): a genome whose fitness is known has its own row (NaN if its
        #: evaluation stopped early or it was never given), a pending genome its parent's,
        #: which orders its trials (:meth:`trial_orders`).
        self.trial_fitness: Optional[npt.NDArray[np.float64]] = None

    def start_from(self, population: npt.ArrayLike) -> None:
        """Make ``population`` (uint16, (population, n_params)) generation 0 in place of the
        random one; only before anything is told. The generator is not touched, so the
        breeding that follows is the same whatever generation 0 was."""
        genes = np.asarray(population)
        if genes.dtype != np.uint16 or genes.shape != (self.population_size, self.n_params):
            raise GAError(
                f"population must be uint16 of shape ({self.population_size}, {self.n_params}), "
                f"got {with_article(genes.dtype)} array of shape {genes.shape}"
            )
        if self.generation != 0 or not np.isnan(self.fitness).all():
            raise GAError("start_from is only allowed before generation 0 is evaluated")
        self.population = genes.copy()

    @property
    def pending(self) -> npt.NDArray[np.intp]:
        """Indices of the current population whose fitness is not known yet."""
        idx: npt.NDArray[np.intp] = np.flatnonzero(np.isnan(self.fitness))
        return idx

    @property
    def complete(self) -> bool:
        """True when every genome of the current generation has a fitness."""
        return not bool(np.isnan(self.fitness).any())

    def ask(self) -> npt.NDArray[np.uint16]:
        """Genomes to evaluate, shape (k, n_params); breeds a new generation if needed."""
        if self.complete:
            self._breed()
        genes: npt.NDArray[np.uint16] = np.ascontiguousarray(self.population[self.pending])
        return genes

    def tell(self, fitness: npt.ArrayLike, trial_fitness: Optional[npt.ArrayLike] = None) -> None:
        """Fitness of the genomes returned by the last ``ask()``, in the same order; with
        ``trial_fitness`` ((k, n_trials), NaN rows for genomes whose evaluation stopped
        early) also their per-trial fitness, kept in :attr:`trial_fitness`."""
        values = _numbers(fitness, "fitness")
        pending = self.pending
        if values.shape != pending.shape:
            raise GAError(f"expected {pending.size} fitness values, got shape {values.shape}")
        if not np.isfinite(values).all():
            raise GAError("fitness values must be finite")
        if trial_fitness is not None:
            rows = _numbers(trial_fitness, "trial_fitness")
            if rows.ndim != 2 or rows.shape[0] != pending.size:
                raise GAError(
                    f"expected trial fitness of shape ({pending.size}, n_trials), got {rows.shape}"
                )
            if self.trial_fitness is None:
                self.trial_fitness = np.full((self.population_size, rows.shape[1]), np.nan)
            elif self.trial_fitness.shape[1] != rows.shape[1]:
                raise GAError(
                    f"expected {self.trial_fitness.shape[1]} trials per genome, got {rows.shape[1]}"
                )
            self.trial_fitness[pending] = rows
        self.fitness[pending] = values

    def trial_orders(self, n_trials: int) -> npt.NDArray[np.intp]:
        """The order of the trials of each pending genome (the rows of the last ``ask()``),
        shape (k, n_trials): its parent's weakest trials first, ties by trial index (a stable
        argsort of the parent's per-trial fitness); trial order where that is not known (no
        :attr:`trial_fitness` yet, or a parent whose row is NaN)."""
        if isinstance(n_trials, bool) or not isinstance(n_trials, (int, np.integer)):
            raise GAError(f"n_trials must be an integer, got {n_trials!r}")
        if not 1 <= n_trials <= _MAX_TRIALS:
            raise GAError(f"n_trials must be in [1, {_MAX_TRIALS}], got {n_trials}")
        pending = self.pending
        orders: npt.NDArray[np.intp] = np.tile(
            np.arange(n_trials, dtype=np.intp), (pending.size, 1)
        )
        if self.trial_fitness is None or self.trial_fitness.shape[1] != n_trials:
            return orders
        keys = self.trial_fitness[pending]
        known = ~np.isnan(keys).any(axis=1)
        orders[known] = np.argsort(keys[known], axis=1, kind="stable")
        return orders

    def stop_bound(self) -> float:
        """The lowest fitness already known in the current generation (its intact copies',
        one per parent), or -inf if none is: a genome scoring below it ranks below every
        parent's copy, so it cannot be among the ``parents`` selected."""
        known = self.fitness[~np.isnan(self.fitness)]
        if known.size < self.parents:
            return float("-inf")
        return float(known.min())

    def ranking(self) -> npt.NDArray[np.intp]:
        """Indices of the current (complete) generation from best to worst."""
        if not self.complete:
            raise GAError("the current generation is not fully evaluated")
        return rank(self.fitness)

    def best(self) -> int:
        """Index of the best genome of the current (complete) generation."""
        return int(self.ranking()[0])

    def _breed(self) -> None:
        chosen = self.ranking()[: self.parents]
        children = np.repeat(self.population[chosen], self.copies_per_parent, axis=0)
        intact = np.zeros(self.population_size, dtype=bool)
        intact[:: self.copies_per_parent] = True
        children[~intact] = mutate(children[~intact], self.mutation_rate, self.rng)
        fitness = np.full(self.population_size, np.nan)
        fitness[intact] = self.fitness[chosen]
        if self.trial_fitness is not None:
            # An intact copy keeps its own row; a mutated child gets its parent's, as the
            # order of its trials (replaced by its own once told).
            self.trial_fitness = np.repeat(
                self.trial_fitness[chosen], self.copies_per_parent, axis=0
            )
        self.population = children
        self.fitness = fitness
        self.generation += 1

    def get_state(self) -> GAState:
        """A copy of the run's state, for a checkpoint."""
        return GAState(
            population=self.population.copy(),
            fitness=self.fitness.copy(),
            generation=self.generation,
            rng_state_json=json.dumps(self.rng.bit_generator.state),
            trial_fitness=None if self.trial_fitness is None else self.trial_fitness.copy(),
        )

    def set_state(self, state: GAState) -> None:
        """Restore a state from :meth:`get_state`; GAError (a ValueError) if it does not fit
        this GA."""
        if not isinstance(state, GAState):
            raise GAError(f"state must be a GAState (from get_state), got {a_kind(state)}")
        population = np.asarray(state.population)
        fitness = np.asarray(state.fitness)
        if population.dtype != np.uint16 or population.shape != (
            self.population_size,
            self.n_params,
        ):
            raise GAError(
                f"population must be uint16 of shape ({self.population_size}, {self.n_params}), "
                f"got {with_article(population.dtype)} array of shape {population.shape}"
            )
        if fitness.shape != (self.population_size,) or fitness.dtype != np.float64:
            raise GAError(f"fitness must be float64 of shape ({self.population_size},)")
        trial_fitness = None
        if state.trial_fitness is not None:
            trial_fitness = np.asarray(state.trial_fitness)
            if (
                trial_fitness.ndim != 2
                or trial_fitness.shape[0] != self.population_size
                or trial_fitness.shape[1] < 1
                or trial_fitness.dtype != np.float64
            ):
                raise GAError(
                    f"trial_fitness must be float64 of shape ({self.population_size}, n_trials)"
                )
        generation = state.generation
        if (
            isinstance(generation, bool)
            or not isinstance(generation, (int, np.integer))
            or generation < 0
        ):
            raise GAError(f"generation must be an integer >= 0, got {generation!r}")
        try:
            rng_state = json.loads(state.rng_state_json)
        except (TypeError, ValueError, RecursionError):
            raise GAError("rng_state_json is not the JSON of a generator state") from None
        bit_generator = self.rng.bit_generator
        if not isinstance(rng_state, dict):
            raise GAError("rng_state_json is not the JSON of a generator state")
        if rng_state.get("bit_generator") != type(bit_generator).__name__:
            raise GAError(f"RNG state is for {rng_state.get('bit_generator')!r}")
        try:
            bit_generator.state = rng_state
        except (TypeError, ValueError, KeyError):
            raise GAError("rng_state_json is not a valid generator state") from None
        self.population = population.copy()
        self.fitness = fitness.copy()
        self.trial_fitness = None if trial_fitness is None else trial_fitness.copy()
        self.generation = int(generation)
