"""The evolution run: replications of the truncation GA with logs, checkpoints and resume.

Layout of an output directory::

    config.toml            the resolved config (the run's identity)
    .lock                  locked (flock) by the process running the run, for its life
    summary.json           written when the run stops (finished or interrupted)
    rep_00/history.csv     one row per generation (HISTORY_COLUMNS)
    rep_00/best_genomes.npy      (generations so far, n_params) uint16
    rep_00/checkpoint.npz        state after the last finished generation
    rep_00/final_population.npy  last generation's genomes (uint16), when complete
    rep_00/final_fitness.npy     and their fitness (float64)

The checkpoint is the source of truth: it is written first (atomically) after each
generation, and on resume ``history.csv`` and ``best_genomes.npy`` are rewritten from it,
so a run killed at any moment resumes to the history an uninterrupted run would have had
(apart from ``wall_s``, which is measured). A replication without a checkpoint has no
results yet: ``--resume`` starts it from generation 0 (also replication 0 of a run killed
before its first checkpoint), and a fresh start may reuse a directory that holds nothing
else (its ``config.toml`` is replaced).

One process at a time: ``evolve`` holds an exclusive ``fcntl.flock`` on ``.lock`` in the
run directory from before it reads or writes anything there until it returns; a second
process on the same directory is refused (RunDirError). The kernel releases the lock when
its process dies, so a run killed by SIGKILL resumes at once. Temporary files of
interrupted writes (``.NAME.tmpPID-HEX``) are removed when a run starts or resumes.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Optional, Protocol, Union

import numpy as np
import numpy.typing as npt

from prehension_rs._checkpoint import (
    CHECKPOINT_FORMAT,
    RepState,
    load_checkpoint,
    resume_identity,
    save_checkpoint,
    with_budget,
)
from prehension_rs._files import (
    DirectoryLock,
    atomic_write,
    atomic_write_text,
    check_out_path,
    own_subdir,
    remove_stale_temporaries,
)
from prehension_rs._history import (
    BEST_TRIAL_COLUMNS,
    COLUMN,
    HISTORY_COLUMNS,
    INT_COLUMNS,
    read_history,
    trial_metrics,
)
from prehension_rs._inputs import read_text
from prehension_rs._native import Config, ConfigError, Evaluator, __version__, model_info
from prehension_rs._origin import (
    Origin,
    identity_digest,
    read_origin,
    read_source,
    remove_origin,
    write_origin,
)
from prehension_rs._progress import LOG, Progress, StopOnSigint, describe_budget
from prehension_rs.config import (
    ConfigSource,
    EvolutionSettings,
    config_digest,
    config_layer,
    load_config,
    run_digest,
)
from prehension_rs.errors import CheckpointError, RunDirError
from prehension_rs.ga import TruncationGA, make_rng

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
    """The resolved config text of a run: ``config`` (over ``base``, a partial config: a
    resumed run's saved one) with the keyword overrides applied."""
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
    if base is None:
        return load_config(None, config, _budget(evolution))
    # A resume: the saved config, then only what the call sets.
    layers = [(_SAVED, base)]
    if config is not None:
        layers.append(config_layer(config))
    try:
        return Config.from_layers(layers, _budget(evolution))
    except ConfigError as exc:
        if str(exc).startswith(f"{_SAVED}: invalid TOML"):
            raise CheckpointError(f"cannot read the saved config.toml: {exc}") from None
        raise


#: How a resume's errors name the run's saved config.toml.
_SAVED = "the saved config"


def _budget(evolution: Mapping[str, int]) -> list[str]:
    return [f"evolution.{key}={value}" for key, value in evolution.items()]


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
    if it had been started with the larger budget. Returns the summary that is also written to
    ``out_dir/summary.json``. RunDirError if another process runs in ``out_dir`` (it holds
    ``out_dir/.lock``) or if ``out_dir`` holds results and ``resume`` is false.

    ``backend`` picks where genomes are evaluated: ``"local"`` (this machine's rayon pool),
    ``"ray"`` (:class:`~prehension_rs.ray_backend.RayEvaluator` on the Ray cluster at
    ``address``, ``actors`` actors of ``threads`` threads each), or a callable
    ``(resolved_config, threads) -> evaluator`` that is a :class:`PopulationEvaluator`
    (``n_params`` and ``evaluate_trials(genes, bounds=None, orders=None)``), and optionally
    has ``close``. Results do not depend on the backend.

    ``evolution.trial_order = "parent_weakest_first"`` (with ``early_stop``; no effect
    without it) runs each new genome's trials in the order of its parent's per-trial
    fitness, weakest first, so that a genome that cannot be selected stops after fewer
    trials; the selection, the best genomes and the best fitness are those of the default
    ``"trial"`` order, bit for bit (the mean and worst columns, which hold the stopped
    genomes' upper bounds, may differ).

    ``concurrent`` replications (1: one after the other) advance in lockstep: each step
    evaluates the new genomes of all of them in one backend call, so that a cluster gets
    ``concurrent`` times more work per call. Each keeps its own generator and files, so
    results do not depend on ``concurrent`` either, and a run may resume with another value.

    ``from_run`` (a run directory) starts every replication from the last population of
    replication ``from_replication`` of that run instead of a random one: generation 0 is
    that population evaluated under ``config``. The run keeps a copy of it and a record of
    where it came from (``origin.json``, ``initial_population.npy``), so that it resumes
    without ``from_run``; given again on a resume, it must name the same run and
    replication.
    """
    if isinstance(concurrent, bool) or not isinstance(concurrent, int) or concurrent < 1:
        raise ConfigError(f"concurrent must be an integer >= 1, got {concurrent!r}")
    out = check_out_path(out_dir, "--out")
    if resume and not (out / "config.toml").is_file():
        raise RunDirError(f"nothing to resume in {os.fspath(out)!r}: it has no config.toml")
    resolved = resolve_run_config(
        config,
        replications=replications,
        generations=generations,
        seed=seed,
        base=_saved_config(out) if resume else None,
    )
    settings = EvolutionSettings.from_config(resolved)
    if out.exists() and not out.is_dir():
        raise RunDirError(f"--out {os.fspath(out)!r} exists and is not a directory")
    if from_run is None and from_replication != 0:
        raise ConfigError("from_replication is only used with from_run (--from RUN_DIR)")
    factory = _backend_factory(backend, address=address, actors=actors, threads=threads)
    with contextlib.ExitStack() as stack:
        shape = {"population": settings.population, "n_params": _n_params(resolved)}
        origin = None
        if from_run is not None and not resume:  # before anything is written
            origin = read_source(from_run, from_replication, **shape)
        if not resume and _holds_results(out):  # before the lock: nothing is created
            _refuse_results(out)
        created = not out.exists()
        out.mkdir(parents=True, exist_ok=True)
        # Held until the run returns: what this process checks below stays true.
        stack.enter_context(DirectoryLock(out / ".lock", what="run"))
        # The config before the evaluator: a run killed during a slow backend start-up (a
        # Ray cluster) resumes, and config.toml alone is no result (a fresh start reuses it).
        identity, saved = _prepare_out_dir(out, resolved, resume=resume, origin=origin)
        if resume:
            origin = read_origin(out, **shape)
            _check_resumed_origin(out, origin, from_run, from_replication)
        try:
            evaluator = factory(resolved, threads)
            close = getattr(evaluator, "close", None)
            if callable(close):
                stack.callback(close)
        except Exception:
            # A backend that fails (a cluster that does not answer) leaves a fresh
            # ``out_dir`` as it was; only a kill leaves the config, to resume from.
            if not resume:
                _undo_fresh_start(out, created=created)
            raise
        return _evolve(
            out,
            resolved,
            identity,
            saved,
            origin,
            settings,
            evaluator,
            resume=resume,
            progress=progress,
            concurrent=concurrent,
        )
    raise AssertionError("unreachable")  # pragma: no cover - for type checkers


def _n_params(resolved: Config) -> int:
    """The genes per genome of a resolved config (before any evaluator exists)."""
    return int(model_info(resolved)["n_params"])


def _check_resumed_origin(
    out: Path,
    origin: Optional[Origin],
    from_run: Union[str, os.PathLike[str], None],
    from_replication: int,
) -> None:
    """On a resume, ``--from`` (if given) must be what the run started from."""
    if from_run is None:
        return
    if origin is None:
        raise RunDirError(
            f"{os.fspath(out)!r} started from a random population, not from --from "
            f"{os.fspath(from_run)!r}; resume without --from"
        )
    if (origin.source, origin.replication) != (os.fspath(from_run), from_replication):
        raise RunDirError(
            f"{os.fspath(out)!r} started from replication {origin.replication} of "
            f"{origin.source!r}, not replication {from_replication} of "
            f"{os.fspath(from_run)!r}; resume without --from"
        )


def _evolve(
    out: Path,
    resolved: Config,
    identity: str,
    saved: str,
    origin: Optional[Origin],
    settings: EvolutionSettings,
    evaluator: PopulationEvaluator,
    *,
    resume: bool,
    progress: bool,
    concurrent: int,
) -> dict[str, Any]:
    trials = resolved.get("trials")
    scored_steps = int(trials["steps"]) - int(trials["score_from_step"])
    run = _Run(
        out=out,
        settings=settings,
        config_sha256=identity_digest(run_digest(identity), origin),
        # Versions before run_digest stamped the digest of the whole saved config.
        legacy_sha256=identity_digest(config_digest(saved), origin),
        origin=origin,
        evaluator=evaluator,
        scored_steps=max(scored_steps, 1),
        n_trials=int(trials["count"]),
        progress=progress,
    )
    with StopOnSigint() as stop:
        results = run.replications(resume=resume, stop=stop, concurrent=concurrent)
    finished = len(results) == settings.replications and all(r["complete"] for r in results)
    summary = _summary(settings, results, interrupted=not finished, origin=origin)
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _orders_trials(settings: EvolutionSettings) -> bool:
    """Whether the run orders new genomes' trials by their parents' (``trial_order``)."""
    return settings.early_stop and settings.trial_order == "parent_weakest_first"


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
    ) -> dict[str, npt.NDArray[Any]]: ...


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


def describe_result(result: Mapping[str, Any]) -> str:
    """One plain line on a replication's result (an entry of ``summary["results"]``): its
    best fitness and how its best genome did, e.g. ``rep 0: best F 0.0007, closest approach
    3.1 cm, grasped in 2/6 trials, held in 0/6 (longest grasp 6 steps)``."""
    head = f"rep {result['replication']}:"
    if "best_fitness" not in result:
        return f"{head} no generation yet"
    parts = [f"{head} best F {float(result['best_fitness']):.4g}"]
    closest = result.get("best_min_distance_m")
    trials = result.get("trials")
    grasped, held = result.get("best_grasped_trials"), result.get("best_held_trials")
    if closest is not None:
        parts.append(f"closest approach {100.0 * float(closest):.1f} cm")
    if grasped is not None and held is not None and trials:
        longest = result.get("best_longest_grasp_run")
        steps = "" if longest is None else f" (longest grasp {int(longest)} steps)"
        parts.append(f"grasped in {int(grasped)}/{trials} trials")
        parts.append(f"held in {int(held)}/{trials}{steps}")
    return ", ".join(parts)


# --- output directory --------------------------------------------------------------------


#: Files of a replication directory that are results: a directory without any of them (a
#: replication killed in its first generation) holds nothing to keep.
_RESULT_FILES = (
    "checkpoint.npz",
    "history.csv",
    "best_genomes.npy",
    "final_population.npy",
    "final_fitness.npy",
)


def _holds_results(out: Path) -> list[str]:
    """The results in ``out``: ``summary.json`` and the result files of its ``rep_*``
    directories (``config.toml`` alone is not one: it names a run that has none yet)."""
    if not out.is_dir():
        return []
    found = []
    for entry in sorted(out.iterdir(), key=lambda e: e.name):
        if entry.name == "summary.json":
            found.append(entry.name)
        elif entry.name.startswith("rep_") and entry.is_dir():
            found += [f"{entry.name}/{n}" for n in _RESULT_FILES if (entry / n).exists()]
        elif entry.name.startswith("rep_"):
            found.append(entry.name)
    return found


def _refuse_results(out: Path) -> None:
    found = _holds_results(out)
    raise RunDirError(
        f"--out {os.fspath(out)!r} already holds results ({', '.join(found[:3])}); "
        "pass --resume to continue that run, or choose another directory"
    )


def _undo_fresh_start(out: Path, *, created: bool) -> None:
    """Remove what a fresh start wrote before its backend failed: its config and origin, then (still
    holding it) its lock, then ``out`` itself if the start created it and it is empty."""
    with contextlib.suppress(FileNotFoundError):
        (out / "config.toml").unlink()
    remove_origin(out)
    if created:
        with contextlib.suppress(OSError):
            (out / ".lock").unlink()
            out.rmdir()


def _saved_config(out: Path) -> str:
    """The config text saved in a run directory: what a resume's config and options apply
    to."""
    path = out / "config.toml"
    try:
        return read_text(path, what="config", error=CheckpointError)
    except (OSError, UnicodeDecodeError) as exc:
        raise CheckpointError(f"cannot read {os.fspath(path)!r}: {exc}") from None


def _prepare_out_dir(
    out: Path, resolved: Config, *, resume: bool, origin: Optional[Origin]
) -> tuple[str, str]:
    """Check ``out`` (under its lock) for a fresh start or a resume; clean up after kills.

    Returns the config text that identifies the run in its checkpoints, and the one saved
    before: the saved ``config.toml`` on a resume (with the larger budget of ``resolved``
    written into it when the run is extended), ``resolved`` (then saved) on a fresh start.
    A config saved by an older version that lacks keys added since resumes as
    ``resume_identity`` says. A fresh start writes its ``origin`` (or removes a stale one)
    before its config.
    """
    saved_path = out / "config.toml"
    if resume:
        if not saved_path.is_file():
            raise RunDirError(f"nothing to resume in {os.fspath(out)!r}: it has no config.toml")
        saved = resume_identity(saved_path, resolved)
        for rep_dir in sorted(out.glob("rep_*")):  # before any replication resumes
            own_subdir(rep_dir)
        remove_stale_temporaries([out, *sorted(out.glob("rep_*"))])
        identity = with_budget(saved, resolved)
        if identity != saved:  # extended: more generations or replications
            atomic_write_text(saved_path, identity)
        return identity, saved
    if _holds_results(out):  # again under the lock: another process may have started
        _refuse_results(out)
    remove_stale_temporaries([out, *sorted(out.glob("rep_*"))])
    if origin is None:
        remove_origin(out)
    else:
        write_origin(out, origin)
    text = resolved.to_toml()
    atomic_write_text(saved_path, text)
    return text, text


# --- the replications -------------------------------------------------------------------


@dataclass
class _Replication:
    """One replication in progress: its GA (with its own generator), state and directory."""

    index: int
    dir: Path
    ga: TruncationGA
    state: RepState

    @property
    def checkpoint(self) -> Path:
        return self.dir / "checkpoint.npz"


@dataclass
class _Run:
    out: Path
    settings: EvolutionSettings
    config_sha256: str
    legacy_sha256: str
    origin: Optional[Origin]
    evaluator: PopulationEvaluator
    scored_steps: int
    n_trials: int
    progress: bool

    def new_ga(self, replication: int) -> TruncationGA:
        s = self.settings
        ga = TruncationGA(
            self.evaluator.n_params,
            population=s.population,
            parents=s.parents,
            copies_per_parent=s.copies_per_parent,
            mutation_rate=s.mutation_rate,
            rng=make_rng(s.seed, replication),
        )
        if self.origin is not None:
            ga.start_from(self.origin.population)
        return ga

    def replications(
        self, *, resume: bool, stop: StopOnSigint, concurrent: int
    ) -> list[dict[str, Any]]:
        """Evolve the replications, up to ``concurrent`` at a time in lockstep; returns the
        summaries of those started, in order.

        The next replication starts as soon as one finishes, and none starts once a stop is
        requested. Each step is one generation of every running replication, however far
        each one is (after a resume they may stand at different generations).
        """
        waiting = list(range(self.settings.replications))
        running: list[_Replication] = []
        results: dict[int, dict[str, Any]] = {}
        announced = False  # the budget is logged once the first replications are open
        bars = Progress(
            self.progress, self.settings, overall=concurrent > 1, n_trials=self.n_trials
        )
        try:
            while True:
                while waiting and len(running) < concurrent and not stop.requested:
                    rep = self._open(waiting.pop(0), resume=resume)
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
                    save_checkpoint(
                        rep.checkpoint,
                        rep.ga,
                        rep.state,
                        config_sha256=self.config_sha256,
                        replication=rep.index,
                    )
                    self._write_logs(rep.dir, rep.state)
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

    def _open(self, replication: int, *, resume: bool) -> _Replication:
        rep_dir = own_subdir(self.out / f"rep_{replication:02d}")
        rep = _Replication(replication, rep_dir, self.new_ga(replication), RepState())
        if resume and rep.checkpoint.exists():
            rep.state = load_checkpoint(
                rep.checkpoint,
                rep.ga,
                config_sha256=self.config_sha256,
                replication=replication,
                also_accept=(self.legacy_sha256,),
            )
            self._write_logs(rep_dir, rep.state)
            if not self._complete(rep):  # the final files of a shorter budget, if extended
                for name in ("final_population.npy", "final_fitness.npy"):
                    with contextlib.suppress(FileNotFoundError):
                        (rep_dir / name).unlink()
        elif resume and (rep_dir / "history.csv").exists():
            raise CheckpointError(
                f"cannot resume: {os.fspath(rep.checkpoint)!r} is missing "
                f"but {rep_dir.name} has a history"
            )
        # No checkpoint and no history: the replication had not finished its first
        # generation (or had not started), so it starts from generation 0.
        return rep

    def _complete(self, rep: _Replication) -> bool:
        return len(rep.state.history) >= self.settings.generations

    def _finish(self, rep: _Replication) -> dict[str, Any]:
        complete = self._complete(rep)
        if complete:
            np_save(rep.dir / "final_population.npy", rep.ga.population)
            np_save(rep.dir / "final_fitness.npy", rep.ga.fitness)
        return self._rep_summary(rep.index, rep.dir, rep.state, complete)

    def _step(self, reps: Sequence[_Replication]) -> None:
        """One generation of each of ``reps``, their genomes evaluated in one batch whose
        per-trial outcomes also give the best genomes' BEST_TRIAL_COLUMNS."""
        started = time.perf_counter()
        asked = [rep.ga.ask() for rep in reps]
        evaluated = [rep.ga.pending for rep in reps]  # population indices of ``asked``
        sizes = [len(genes) for genes in asked]
        genes = np.concatenate(asked)
        ordered = _orders_trials(self.settings)
        if self.settings.early_stop:
            # Each replication's intact copies already have their fitness: a new genome
            # below the lowest of them cannot be selected (exact early termination).
            bounds = np.repeat([r.ga.stop_bound() for r in reps], sizes).tolist()
            if ordered:
                # Each child's parent's weakest trials first: it stops sooner if it must.
                orders = np.concatenate([r.ga.trial_orders(self.n_trials) for r in reps])
                details = self.evaluator.evaluate_trials(
                    genes, bounds=bounds, orders=orders.tolist()
                )
            else:
                details = self.evaluator.evaluate_trials(genes, bounds=bounds)
        else:
            details = self.evaluator.evaluate_trials(genes)
        offsets = np.cumsum(sizes)[:-1]
        stopped = np.asarray(details.get("stopped", np.zeros(len(genes), dtype=bool)))
        totals = np.split(np.asarray(details["total"]), offsets)
        if ordered:
            # Kept for the children's order: a stopped genome's trials are partial (NaN).
            trial_fitness = np.array(details["fitness"], dtype=np.float64)
            trial_fitness[stopped] = np.nan
            for rep, part, rows in zip(reps, totals, np.split(trial_fitness, offsets)):
                rep.ga.tell(part, trial_fitness=rows)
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
        measured = self._besttrial_metrics(reps, best_genomes, fresh)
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

    def _besttrial_metrics(
        self,
        reps: Sequence[_Replication],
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
            details = self.evaluator.evaluate_trials(np.stack([genomes[i] for i in new]))
            for row, i in enumerate(new):
                known[i] = trial_metrics(details, row, self.scored_steps)
        return [metrics for metrics in known if metrics is not None]

    def _write_logs(self, rep_dir: Path, state: RepState) -> None:
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(HISTORY_COLUMNS)
        for row in state.history:
            writer.writerow(
                [
                    str(int(v)) if name in INT_COLUMNS and np.isfinite(v) else repr(v)
                    for name, v in zip(HISTORY_COLUMNS, row)
                ]
            )
        atomic_write_text(rep_dir / "history.csv", buffer.getvalue())
        np_save(
            rep_dir / "best_genomes.npy",
            np.array(state.best_genomes, dtype=np.uint16).reshape(-1, self.evaluator.n_params),
        )

    def _rep_summary(
        self, replication: int, rep_dir: Path, state: RepState, complete: bool
    ) -> dict[str, Any]:
        entry: dict[str, Any] = {
            "replication": replication,
            "dir": rep_dir.name,
            "complete": complete,
            "generations_done": len(state.history),
            "evaluations": state.evaluations,
            "wall_s": state.wall_s,
            "trials": self.n_trials,
        }
        if state.history:
            best = np.array([row[1] for row in state.history])
            first = state.history[0]
            last = state.history[-1]
            entry.update(
                first_best_fitness=first[1],
                best_fitness=last[1],
                best_generation=int(np.argmax(best)),
                final_mean_fitness=last[2],
            )
            # The last best genome's trials; None where not measured (or, for the closest
            # approach, where every trial diverged): JSON has no NaN or infinity.
            for name in BEST_TRIAL_COLUMNS:
                value = last[COLUMN[name]]
                entry[name] = (
                    None if not np.isfinite(value) else int(value) if name in INT_COLUMNS else value
                )
        return entry


def np_save(path: Path, array: npt.NDArray[Any]) -> None:
    """``np.save`` through :func:`atomic_write`."""
    atomic_write(path, lambda handle: np.save(handle, array, allow_pickle=False))


def _summary(
    settings: EvolutionSettings,
    results: Sequence[Mapping[str, Any]],
    *,
    interrupted: bool,
    origin: Optional[Origin] = None,
) -> dict[str, Any]:
    scored = [r for r in results if "best_fitness" in r]
    best = max(scored, key=lambda r: float(r["best_fitness"]), default=None)
    return {
        "prehension_rs_version": __version__,
        "config": "config.toml",
        "complete": not interrupted,
        "interrupted": interrupted,
        "seed": settings.seed,
        "generations": settings.generations,
        "replications": settings.replications,
        "best": None
        if best is None
        else {"replication": best["replication"], "fitness": best["best_fitness"]},
        "results": list(results),
        **({} if origin is None else {"from": origin.record()}),
    }
