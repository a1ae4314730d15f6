"""The evolution run: replications of the truncation GA, their backends and their loop. The
run directory it writes (layout, lock, checkpoints, resume) is :mod:`prehension_rs.run_dir`.

``concurrent`` replications (1: one after the other) advance in lockstep: each step
evaluates the new genomes of all of them in one backend call, so that a cluster gets
``concurrent`` times more work per call. Each keeps its own generator and files, so
results do not depend on ``concurrent`` either, and a run may resume with another value.

``evolution.trial_order = "parent_weakest_first"`` (with ``early_stop``; no effect
without it) runs each new genome's trials in the order of its parent's per-trial
fitness, weakest first, so that a genome that cannot be selected stops after fewer
trials; the selection, the best genomes and the best fitness are those of the default
``"trial"`` order, bit for bit (the mean and worst columns, which hold the stopped
genomes' upper bounds, may differ). So a resume may change it: the replications that
start after the resume take the new order, and one that has started keeps its own (its
checkpoint records it), so that each replication's files are those of one order.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Callable, Optional, Protocol, Union

import numpy as np
import numpy.typing as npt

from prehension_rs._native import Config, ConfigError, Evaluator, model_info
from prehension_rs._progress import LOG, Progress, StopOnSigint, describe_budget
from prehension_rs.config import (
    ConfigSource,
    EvolutionSettings,
    config_layer,
    load_config,
)
from prehension_rs.errors import CheckpointError, RunDirError
from prehension_rs.ga import TruncationGA, make_rng
from prehension_rs.run_dir import (
    BEST_TRIAL_COLUMNS,
    CHECKPOINT_FORMAT,
    COLUMN,
    HISTORY_COLUMNS,
    Replication,
    RunWriter,
    describe_result,
    out_dir_path,
    read_history,
    saved_config,
    trial_metrics,
)

__all__ = [
    "BACKENDS",
    "BEST_TRIAL_COLUMNS",
    "CHECKPOINT_FORMAT",
    "HISTORY_COLUMNS",
    "BackendFactory",
    "PopulationEvaluator",
    "describe_result",
    "evolve",
    "read_history",
    "resolve_run_config",
]


def resolve_run_config(
    config: ConfigSource | None,
    *,
    replications: Optional[int] = None,
    generations: Optional[int] = None,
    seed: Optional[int] = None,
    base: Optional[str] = None,
) -> Config:
    """The config of a run: ``config`` (over ``base``, a resumed run's saved config text:
    then only what ``config`` says applies) with the keyword overrides applied."""
    evolution: dict[str, int] = {}
    for key, value in (
        ("replications", replications),
        ("generations", generations),
        ("seed", seed),
    ):
        if value is not None:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"evolution.{key} must be an integer, got {value!r}")
            evolution[key] = value
    budget = [f"evolution.{key}={value}" for key, value in evolution.items()]
    if base is None:
        return load_config(None, config, budget)
    layers = [(_SAVED, base)]
    if config is not None:
        layers.append(config_layer(config))
    try:
        return Config.from_layers(layers, budget)
    except ConfigError as exc:
        if str(exc).startswith(f"{_SAVED}: invalid TOML"):
            raise CheckpointError(f"cannot read the saved config.toml: {exc}") from None
        raise


#: How a resume's errors name the run's saved config.toml.
_SAVED = "the saved config"


def evolve(
    config: ConfigSource | None,
    out_dir: Union[str, os.PathLike[str]],
    *,
    replications: Optional[int] = None,
    generations: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    resume: bool = False,
    progress: bool = True,
    backend: Union[str, BackendFactory] = "local",
    address: Optional[str] = None,
    actors: Optional[int] = None,
    concurrent: int = 1,
    from_run: Union[str, os.PathLike[str], None] = None,
    from_replication: int = 0,
) -> dict[str, Any]:
    """Run (or resume) the paper's evolution and write its results to ``out_dir``.

    ``config`` is TOML text (a ``str``), nested dicts or a TOML file as a
    ``pathlib.Path`` (``None``: the paper's defaults); ``replications``, ``generations``
    and ``seed`` override its ``[evolution]`` keys. ``threads`` sets the evaluator's pool
    (results do not depend on it). Ctrl-C stops at the next generation boundary with
    everything saved; ``resume=True`` continues it, from generation 0 for a replication
    that has no checkpoint yet. On a resume, ``config`` and the keyword overrides apply
    over the run's saved ``config.toml`` (``None``: the saved config as it is), and a key
    they set to another value is refused by name (ConfigError), except the budget:
    ``generations`` and ``replications`` may grow, which extends a finished run exactly as
    if it had been started with the larger budget; and ``trial_order`` may change, for the
    replications that start after the resume (the module doc says why). Returns the
    summary that is also written to ``out_dir/summary.json``. RunDirError if another
    process runs in ``out_dir`` (it holds ``out_dir/.lock``) or if ``out_dir`` holds
    results and ``resume`` is false.

    ``backend`` picks where genomes are evaluated: ``"local"`` (this machine's rayon pool),
    ``"ray"`` (:class:`~prehension_rs.ray_backend.RayEvaluator` on the Ray cluster at
    ``address``, ``actors`` actors of ``threads`` threads each), or a callable
    ``(resolved_config, threads) -> evaluator`` that is a :class:`PopulationEvaluator`
    (``n_params`` and ``evaluate_trials(genes, bounds=None, orders=None)``), and optionally
    has ``close``. Results do not depend on the backend, nor on ``concurrent`` (the module
    doc says how ``concurrent`` replications advance in lockstep and
    ``evolution.trial_order`` orders trials).

    ``from_run`` (a run directory) starts every replication from the last population of
    replication ``from_replication`` of that run instead of a random one, evaluated under
    ``config`` (kept in the run: :mod:`prehension_rs.run_dir.origin`, so that it resumes
    without it; given again on a resume, it must name the same run and replication).
    """
    if isinstance(concurrent, bool) or not isinstance(concurrent, int) or concurrent < 1:
        raise ConfigError(f"concurrent must be an integer >= 1, got {concurrent!r}")
    out = out_dir_path(out_dir, resume=resume)
    resolved = resolve_run_config(
        config,
        replications=replications,
        generations=generations,
        seed=seed,
        base=saved_config(out) if resume else None,
    )
    settings = EvolutionSettings.from_config(resolved)
    if out.exists() and not out.is_dir():
        raise RunDirError(f"--out {os.fspath(out)!r} exists and is not a directory")
    if from_run is None and from_replication != 0:
        raise ConfigError("from_replication is only used with from_run (--from RUN_DIR)")
    factory = _backend_factory(backend, address=address, actors=actors, threads=threads)
    n_params = _n_params(resolved)
    with contextlib.ExitStack() as stack:
        files = RunWriter.open(
            stack,
            out,
            resolved,
            resume=resume,
            from_run=from_run,
            from_replication=from_replication,
            population=settings.population,
            n_params=n_params,
            new_ga=lambda replication: seeded_ga(settings, n_params, replication),
        )
        with files.undone_on_failure():
            evaluator = _start_backend(factory, resolved, threads, settings, stack)
        return _evolve(files, resolved, settings, evaluator, progress, concurrent)
    raise AssertionError("unreachable")  # pragma: no cover - for type checkers


def seeded_ga(settings: EvolutionSettings, n_params: int, replication: int) -> TruncationGA:
    """Replication ``replication``'s GA under ``settings``, its generator seeded, its
    population the random one (a run from another's population starts it from that)."""
    return TruncationGA(
        n_params,
        population=settings.population,
        parents=settings.parents,
        copies_per_parent=settings.copies_per_parent,
        mutation_rate=settings.mutation_rate,
        rng=make_rng(settings.seed, replication),
    )


def _n_params(resolved: Config) -> int:
    """The genes per genome of a resolved config (before any evaluator exists)."""
    return int(model_info(resolved)["n_params"])


def _start_backend(
    factory: BackendFactory,
    resolved: Config,
    threads: Optional[int],
    settings: EvolutionSettings,
    stack: contextlib.ExitStack,
) -> PopulationEvaluator:
    """The run's evaluator, closed (if it has ``close``) when ``stack`` closes; ConfigError
    if it lacks what ``settings`` ask of it."""
    evaluator = factory(resolved, threads)
    close = getattr(evaluator, "close", None)
    if callable(close):
        stack.callback(close)
    return evaluator


def _evolve(
    files: RunWriter,
    resolved: Config,
    settings: EvolutionSettings,
    evaluator: PopulationEvaluator,
    progress: bool,
    concurrent: int,
) -> dict[str, Any]:
    trials = resolved.get("trials")
    scored_steps = int(trials["steps"]) - int(trials["score_from_step"])
    run = _Run(
        files=files,
        settings=settings,
        evaluator=evaluator,
        scored_steps=max(scored_steps, 1),
        n_trials=int(trials["count"]),
        progress=progress,
    )
    with StopOnSigint() as stop:
        results = run.replications(stop=stop, concurrent=concurrent)
    finished = len(results) == settings.replications and all(r["complete"] for r in results)
    return files.write_summary(settings, results, interrupted=not finished)


def _orders_trials(settings: EvolutionSettings, rep: Replication) -> bool:
    """Whether replication ``rep`` orders its new genomes' trials by their parents' (its
    own ``trial_order``, under the run's ``early_stop``)."""
    return settings.early_stop and rep.state.trial_order == "parent_weakest_first"


class PopulationEvaluator(Protocol):
    """What the run loop calls of an evaluator, and nothing else (the native ``Evaluator``
    and :class:`~prehension_rs.ray_backend.RayEvaluator` are ones): the per-trial outcomes of
    a population and its fitness (``total``), in one call; with ``evolution.early_stop``
    with each genome's bound (and ``stopped``), with ``evolution.trial_order =
    "parent_weakest_first"`` also with each genome's trial order."""

    @property
    def n_params(self) -> int: ...

    def evaluate_trials(
        self,
        genes: npt.NDArray[Any],
        bounds: Optional[Sequence[float]] = None,
        orders: Optional[Sequence[Sequence[int]]] = None,
    ) -> Mapping[str, Any]: ...


#: Makes the evaluator of a run from its resolved config text and ``threads``.
BackendFactory = Callable[[Config, Optional[int]], PopulationEvaluator]

#: Names accepted by ``backend``.
BACKENDS: tuple[str, ...] = ("local", "ray")


def _backend_factory(
    backend: Union[str, BackendFactory],
    *,
    address: Optional[str],
    actors: Optional[int],
    threads: Optional[int] = None,
) -> BackendFactory:
    if callable(backend):
        return backend
    if backend == "local":
        for name, value in (("address", address), ("actors", actors)):
            if value is not None:
                raise ConfigError(f"{name} is only used with backend 'ray', not 'local'")
        return Evaluator
    if backend == "ray":
        from prehension_rs.ray_backend import RayEvaluator, check_plan, import_ray

        check_plan(threads, actors)
        import_ray()  # before anything is written: a missing Ray is a one-line error

        def make(resolved: Config, threads: Optional[int]) -> PopulationEvaluator:
            return RayEvaluator(resolved, threads, address=address, actors=actors)

        return make
    raise ConfigError(f"unknown backend {backend!r}; allowed: {', '.join(BACKENDS)}")


@dataclass
class _Run:
    """The evolution loop: the replications' GAs, stepped a generation at a time, their
    files kept by ``files`` (the run directory)."""

    files: RunWriter
    settings: EvolutionSettings
    evaluator: PopulationEvaluator
    scored_steps: int
    n_trials: int
    progress: bool

    def new_ga(self, replication: int) -> TruncationGA:
        ga = seeded_ga(self.settings, self.evaluator.n_params, replication)
        if self.files.origin is not None:
            ga.start_from(self.files.origin.population)
        return ga

    def replications(self, *, stop: StopOnSigint, concurrent: int) -> list[dict[str, Any]]:
        """Evolve the replications, up to ``concurrent`` at a time in lockstep; returns the
        summaries of those started, in order.

        The next replication starts as soon as one finishes, and none starts once a stop is
        requested. Each step is one generation of every running replication, however far
        each one is (after a resume they may stand at different generations).
        """
        waiting = list(range(self.settings.replications))
        running: list[Replication] = []
        results: dict[int, dict[str, Any]] = {}
        announced = False  # the budget is logged once the first replications are open
        bars = Progress(
            self.progress, self.settings, overall=concurrent > 1, n_trials=self.n_trials
        )
        try:
            while True:
                while waiting and len(running) < concurrent and not stop.requested:
                    rep = self._open(waiting.pop(0))
                    bars.start(rep)
                    if self._complete(rep):
                        results[rep.index] = self._finish(rep)
                        bars.finish(rep)
                    else:
                        running.append(rep)
                if not running or stop.requested:
                    break
                if not announced:
                    for line in describe_budget(self.settings, self.n_trials, self.scored_steps):
                        LOG.info("%s", line)
                    announced = True
                try:
                    self._step(running)
                except KeyboardInterrupt:
                    stop.requested = True
                    break
                for rep in running:
                    self.files.save_generation(rep)
                bars.advance(running)
                for rep in [r for r in running if self._complete(r)]:
                    results[rep.index] = self._finish(rep)
                    bars.finish(rep)
                    running.remove(rep)
        finally:
            bars.close()
        for rep in running:  # stopped part-way
            results[rep.index] = self._finish(rep)
        return [results[index] for index in sorted(results)]

    def _open(self, replication: int) -> Replication:
        ga = self.new_ga(replication)
        rep = self.files.open_replication(replication, ga, generations=self.settings.generations)
        own, run = rep.state.trial_order, self.settings.trial_order
        if self.settings.early_stop and own != run and not self._complete(rep):
            LOG.info(
                "rep %02d keeps the trial order it started with (%s; the replications that "
                "start now: %s)",
                rep.index,
                own,
                run,
            )
        return rep

    def _complete(self, rep: Replication) -> bool:
        return len(rep.state.history) >= self.settings.generations

    def _finish(self, rep: Replication) -> dict[str, Any]:
        return self.files.finish_replication(
            rep, complete=self._complete(rep), n_trials=self.n_trials
        )

    def _step(self, reps: Sequence[Replication]) -> None:
        """One generation of each of ``reps``, their genomes evaluated in one batch whose
        per-trial outcomes also give the best genomes' BEST_TRIAL_COLUMNS."""
        started = time.perf_counter()
        asked = [rep.ga.ask() for rep in reps]
        evaluated = [rep.ga.pending for rep in reps]  # population indices of ``asked``
        sizes = [len(genes) for genes in asked]
        genes = np.concatenate(asked)
        details = _evaluate(self.evaluator, self.settings, reps, genes, sizes, self.n_trials)
        offsets = np.cumsum(sizes)[:-1]
        stopped = np.asarray(details.get("stopped", np.zeros(len(genes), dtype=bool)))
        totals = np.split(np.asarray(details["total"]), offsets)
        if any(_orders_trials(self.settings, rep) for rep in reps):
            # Kept for the children's order: a stopped genome's trials are partial (NaN).
            trial_fitness = np.array(details["fitness"], dtype=np.float64)
            trial_fitness[stopped] = np.nan
            for rep, part, rows in zip(reps, totals, np.split(trial_fitness, offsets)):
                kept = rows if _orders_trials(self.settings, rep) else None
                rep.ga.tell(part, trial_fitness=kept)
        else:
            for rep, part in zip(reps, totals):
                rep.ga.tell(part)
        bests = [rep.ga.best() for rep in reps]
        best_genomes = [rep.ga.population[best].copy() for rep, best in zip(reps, bests)]
        fresh: list[Optional[tuple[float, ...]]] = []
        for first_row, indices, best in zip([0, *offsets], evaluated, bests):
            where = np.flatnonzero(indices == best)
            row = int(first_row) + int(where[0]) if where.size else -1
            fresh.append(
                trial_metrics(details, row, self.scored_steps)
                if row >= 0 and not stopped[row]
                else None
            )
        measured = _best_trial_metrics(self.evaluator, self.scored_steps, reps, best_genomes, fresh)
        elapsed = time.perf_counter() - started
        for rep, genes, best, best_genome, metrics in zip(
            reps, asked, bests, best_genomes, measured
        ):
            state, ga = rep.state, rep.ga
            state.history.append(
                (
                    float(ga.generation),
                    float(ga.fitness[best]),
                    float(ga.fitness.mean()),
                    float(ga.fitness.min()),
                    *metrics,
                    float(state.evaluations + len(genes)),
                    state.wall_s + elapsed,
                )
            )
            state.best_genomes.append(best_genome)


def _evaluate(
    evaluator: PopulationEvaluator,
    settings: EvolutionSettings,
    reps: Sequence[Replication],
    genes: npt.NDArray[np.uint16],
    sizes: Sequence[int],
    n_trials: int,
) -> Mapping[str, Any]:
    """The per-trial outcomes of ``genes``, the new genomes of ``reps`` (``sizes`` of each),
    in one call: bounded with ``early_stop``, in their parents' order in the replications
    whose ``trial_order`` says so (trial order, the same bits as none, in the others)."""
    if settings.early_stop:
        # Each replication's intact copies already have their fitness: a new genome
        # below the lowest of them cannot be selected (exact early termination).
        bounds = np.repeat([r.ga.stop_bound() for r in reps], sizes).tolist()
        if any(_orders_trials(settings, r) for r in reps):
            # Each child's parent's weakest trials first: it stops sooner if it must.
            orders = np.concatenate(
                [
                    r.ga.trial_orders(n_trials)
                    if _orders_trials(settings, r)
                    else np.tile(np.arange(n_trials), (size, 1))
                    for r, size in zip(reps, sizes)
                ]
            )
            return evaluator.evaluate_trials(genes, bounds=bounds, orders=orders.tolist())
        return evaluator.evaluate_trials(genes, bounds=bounds)
    return evaluator.evaluate_trials(genes)


def _best_trial_metrics(
    evaluator: PopulationEvaluator,
    scored_steps: int,
    reps: Sequence[Replication],
    genomes: Sequence[npt.NDArray[np.uint16]],
    fresh: Sequence[Optional[tuple[float, ...]]],
) -> list[tuple[float, ...]]:
    """The BEST_TRIAL_COLUMNS of each replication's best genome: ``fresh`` (from this
    step's evaluation) where it was evaluated in this step; else, a best genome that is
    still the previous generation's (an intact copy) has them in the history, also after
    a resume (unless that row predates a column); the rest (rare: an intact copy that
    ties with the previous best) are evaluated together in one call."""
    first, last = COLUMN[BEST_TRIAL_COLUMNS[0]], COLUMN[BEST_TRIAL_COLUMNS[-1]] + 1
    known: list[Optional[tuple[float, ...]]] = []
    for rep, genome, metrics in zip(reps, genomes, fresh):
        state = rep.state
        previous = state.history[-1][first:last] if state.history else None
        same = bool(state.best_genomes) and np.array_equal(state.best_genomes[-1], genome)
        if metrics is None and same and previous is not None and not np.isnan(previous).any():
            metrics = previous
        known.append(metrics)
    new = [i for i, metrics in enumerate(known) if metrics is None]
    if new:
        details = evaluator.evaluate_trials(np.stack([genomes[i] for i in new]))
        for row, i in enumerate(new):
            known[i] = trial_metrics(details, row, scored_steps)
    return [metrics for metrics in known if metrics is not None]
