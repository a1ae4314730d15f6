"""The evolution run: replications of the truncation GA with logs, checkpoints and resume.

Layout of an output directory::

    config.toml            the resolved config (the run's identity)
    summary.json           written when the run stops (finished or interrupted)
    rep_00/history.csv     one row per generation (HISTORY_COLUMNS)
    rep_00/best_genomes.npy      (generations so far, n_params) uint16
    rep_00/checkpoint.npz        state after the last finished generation
    rep_00/final_population.npy  last generation's genomes (uint16), when complete
    rep_00/final_fitness.npy     and their fitness (float64)

The checkpoint is the source of truth: it is written first (atomically) after each
generation, and on resume ``history.csv`` and ``best_genomes.npy`` are rewritten from it,
so a run killed at any moment resumes to the history an uninterrupted run would have had
(apart from ``wall_s``, which is measured).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import signal
import threading
import time
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any, Callable, Optional, Protocol, Union

import numpy as np
import numpy.typing as npt

from prehension_rs import _toml
from prehension_rs._files import atomic_write, atomic_write_text
from prehension_rs._native import ConfigError, Evaluator, __version__, resolve_config
from prehension_rs.config import ConfigSource, EvolutionSettings, to_dict
from prehension_rs.errors import CheckpointError, RunDirError
from prehension_rs.ga import GAState, TruncationGA, make_rng

__all__ = [
    "BACKENDS",
    "CHECKPOINT_FORMAT",
    "HISTORY_COLUMNS",
    "BackendFactory",
    "PopulationEvaluator",
    "evolve",
    "read_history",
    "resolve_run_config",
]

#: Columns of ``history.csv``; ``evaluations`` is cumulative and ``wall_s`` is cumulative
#: wall time of the replication (including time before a resume).
HISTORY_COLUMNS: tuple[str, ...] = (
    "generation",
    "best",
    "mean",
    "worst",
    "best_grasp_fraction",
    "evaluations",
    "wall_s",
)
_INT_COLUMNS = frozenset({"generation", "evaluations"})

#: Version of the checkpoint layout; a checkpoint of another version is refused.
CHECKPOINT_FORMAT = 1

_CHECKPOINT_KEYS = (
    "format",
    "config_sha256",
    "replication",
    "population",
    "fitness",
    "generation",
    "rng_state",
    "history",
    "best_genomes",
)


def resolve_run_config(
    config: ConfigSource | None,
    *,
    replications: Optional[int] = None,
    generations: Optional[int] = None,
    seed: Optional[int] = None,
) -> str:
    """The resolved config text of a run: ``config`` with the keyword overrides applied."""
    doc = {} if config is None else to_dict(config)
    evolution = dict(doc.get("evolution", {}))
    for key, value in (
        ("replications", replications),
        ("generations", generations),
        ("seed", seed),
    ):
        if value is not None:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"evolution.{key} must be an integer, got {value!r}")
            evolution[key] = value
    if evolution:
        doc["evolution"] = evolution
    return resolve_config(_toml.dumps(doc))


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
) -> dict[str, Any]:
    """Run (or resume) the paper's evolution and write its results to ``out_dir``.

    ``config`` is TOML text, nested dicts or a TOML file path (``None``: the paper's
    defaults); ``replications``, ``generations`` and ``seed`` override its ``[evolution]``
    keys. ``threads`` sets the evaluator's pool (results do not depend on it). Ctrl-C stops
    at the next generation boundary with everything saved; ``resume=True`` continues it.
    Returns the summary that is also written to ``out_dir/summary.json``.

    ``backend`` picks where genomes are evaluated: ``"local"`` (this machine's rayon pool),
    ``"ray"`` (:class:`~prehension_rs.ray_backend.RayEvaluator` on the Ray cluster at
    ``address``, ``actors`` actors of ``threads`` threads each), or a callable
    ``(resolved_config_toml, threads) -> evaluator`` with ``n_params``, ``evaluate`` and
    ``evaluate_trials`` (and optionally ``close``). Results do not depend on the backend.
    """
    resolved = resolve_run_config(
        config, replications=replications, generations=generations, seed=seed
    )
    settings = EvolutionSettings.from_toml(resolved)
    out = Path(out_dir)
    factory = _backend_factory(backend, address=address, actors=actors)
    # The evaluator first: a cluster that does not answer leaves ``out_dir`` untouched.
    evaluator = factory(resolved, threads)
    try:
        _prepare_out_dir(out, resolved, resume=resume)
        return _evolve(out, resolved, settings, evaluator, resume=resume, progress=progress)
    finally:
        close = getattr(evaluator, "close", None)
        if callable(close):
            close()


def _evolve(
    out: Path,
    resolved: str,
    settings: EvolutionSettings,
    evaluator: PopulationEvaluator,
    *,
    resume: bool,
    progress: bool,
) -> dict[str, Any]:
    trials = _toml.loads(resolved).get("trials", {})
    scored_steps = int(trials.get("steps", 400)) - int(trials.get("score_from_step", 200))
    run = _Run(
        out=out,
        settings=settings,
        config_sha256=_config_digest(resolved),
        evaluator=evaluator,
        scored_steps=max(scored_steps, 1),
        progress=progress,
    )
    with _StopOnSigint() as stop:
        results = []
        for replication in range(settings.replications):
            result = run.replication(replication, resume=resume, stop=stop)
            results.append(result)
            if not result["complete"] or stop.requested:
                break
    finished = len(results) == settings.replications and all(r["complete"] for r in results)
    summary = _summary(settings, results, interrupted=not finished)
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


class PopulationEvaluator(Protocol):
    """What the run loop needs of an evaluator (the native ``Evaluator`` is one)."""

    @property
    def n_params(self) -> int: ...

    def evaluate(self, genes: npt.NDArray[Any]) -> npt.NDArray[np.float64]: ...

    def evaluate_trials(self, genes: npt.NDArray[Any]) -> dict[str, npt.NDArray[Any]]: ...


#: Makes the evaluator of a run from its resolved config text and ``threads``.
BackendFactory = Callable[[str, Optional[int]], PopulationEvaluator]

#: Names accepted by ``backend``.
BACKENDS: tuple[str, ...] = ("local", "ray")


def _backend_factory(
    backend: Union[str, BackendFactory], *, address: Optional[str], actors: Optional[int]
) -> BackendFactory:
    if callable(backend):
        return backend
    if backend == "local":
        for name, value in (("address", address), ("actors", actors)):
            if value is not None:
                raise ConfigError(f"{name} is only used with backend 'ray', not 'local'")
        return Evaluator
    if backend == "ray":
        from prehension_rs.ray_backend import RayEvaluator, _import_ray

        _import_ray()  # before anything is written: a missing Ray is a one-line error

        def make(resolved: str, threads: Optional[int]) -> PopulationEvaluator:
            return RayEvaluator(resolved, threads, address=address, actors=actors)

        return make
    raise ConfigError(f"unknown backend {backend!r}; allowed: {', '.join(BACKENDS)}")


def _config_digest(resolved: str) -> str:
    # Of the values, not the text, so that a reformatted but equal config still resumes.
    canonical = json.dumps(_toml.loads(resolved), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def read_history(path: Union[str, os.PathLike[str]]) -> list[dict[str, float]]:
    """Rows of a ``history.csv`` as dicts of numbers."""
    with open(path, newline="", encoding="utf-8") as handle:
        return [
            {k: (int(v) if k in _INT_COLUMNS else float(v)) for k, v in row.items()}
            for row in csv.DictReader(handle)
        ]


# --- output directory --------------------------------------------------------------------


def _holds_results(out: Path) -> list[str]:
    if not out.is_dir():
        return []
    return sorted(
        entry.name
        for entry in out.iterdir()
        if entry.name in ("config.toml", "summary.json") or entry.name.startswith("rep_")
    )


def _prepare_out_dir(out: Path, resolved: str, *, resume: bool) -> None:
    if out.exists() and not out.is_dir():
        raise RunDirError(f"--out {os.fspath(out)!r} exists and is not a directory")
    saved_path = out / "config.toml"
    if resume:
        if not saved_path.is_file():
            raise RunDirError(f"nothing to resume in {os.fspath(out)!r}: it has no config.toml")
        try:
            saved = saved_path.read_text("utf-8")
            saved_doc = _toml.loads(saved)
        except (OSError, UnicodeDecodeError, _toml.TOMLDecodeError) as exc:
            raise CheckpointError(f"cannot read {os.fspath(saved_path)!r}: {exc}") from None
        difference = _first_difference(saved_doc, _toml.loads(resolved))
        if difference is not None:
            raise ConfigError(
                f"the config differs from the one saved in {os.fspath(saved_path)!r} "
                f"({difference}); resume with the settings of the original run"
            )
        return
    found = _holds_results(out)
    if found:
        raise RunDirError(
            f"--out {os.fspath(out)!r} already holds results ({', '.join(found[:3])}); "
            "pass --resume to continue that run, or choose another directory"
        )
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(saved_path, resolved)


def _first_difference(a: Any, b: Any, path: str = "") -> Optional[str]:
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        for key in sorted(set(a) | set(b)):
            where = f"{path}.{key}" if path else str(key)
            if key not in a:
                return f"{where}: absent -> {b[key]!r}"
            if key not in b:
                return f"{where}: {a[key]!r} -> absent"
            found = _first_difference(a[key], b[key], where)
            if found is not None:
                return found
        return None
    if a != b:
        return f"{path}: saved {a!r}, now {b!r}"
    return None


# --- one replication --------------------------------------------------------------------


@dataclass
class _RepState:
    """History and best genomes so far, kept in step with the checkpoint."""

    history: list[tuple[float, ...]] = field(default_factory=list)
    best_genomes: list[npt.NDArray[np.uint16]] = field(default_factory=list)

    @property
    def evaluations(self) -> int:
        return int(self.history[-1][5]) if self.history else 0

    @property
    def wall_s(self) -> float:
        return float(self.history[-1][6]) if self.history else 0.0


@dataclass
class _Run:
    out: Path
    settings: EvolutionSettings
    config_sha256: str
    evaluator: PopulationEvaluator
    scored_steps: int
    progress: bool
    _grasp_cache: dict[bytes, float] = field(default_factory=dict)

    def new_ga(self, replication: int) -> TruncationGA:
        s = self.settings
        return TruncationGA(
            self.evaluator.n_params,
            population=s.population,
            parents=s.parents,
            copies_per_parent=s.copies_per_parent,
            mutation_rate=s.mutation_rate,
            rng=make_rng(s.seed, replication),
        )

    def replication(self, replication: int, *, resume: bool, stop: _StopOnSigint) -> dict[str, Any]:
        rep_dir = self.out / f"rep_{replication:02d}"
        checkpoint = rep_dir / "checkpoint.npz"
        ga = self.new_ga(replication)
        state = _RepState()
        if resume and checkpoint.exists():
            state = self._load_checkpoint(checkpoint, ga, replication)
            self._write_logs(rep_dir, state)
        elif resume and (rep_dir / "history.csv").exists():
            raise CheckpointError(
                f"cannot resume: {os.fspath(checkpoint)!r} is missing "
                f"but {rep_dir.name} has a history"
            )
        elif resume and replication == 0:
            raise CheckpointError(f"cannot resume: no checkpoint in {os.fspath(self.out)!r}")
        rep_dir.mkdir(parents=True, exist_ok=True)

        total = self.settings.generations
        done = len(state.history)
        bar = _progress_bar(self.progress, total, done, f"rep {replication:02d}")
        try:
            while len(state.history) < total and not stop.requested:
                try:
                    self._generation(ga, state)
                except KeyboardInterrupt:
                    stop.requested = True
                    break
                self._save_checkpoint(checkpoint, ga, state, replication)
                self._write_logs(rep_dir, state)
                row = state.history[-1]
                if bar is not None:
                    last_wall = state.history[-2][6] if len(state.history) > 1 else 0.0
                    last_evals = state.history[-2][5] if len(state.history) > 1 else 0.0
                    rate = (row[5] - last_evals) / max(row[6] - last_wall, 1e-9)
                    bar.set_postfix(
                        {"best": f"{row[1]:.5f}", "mean": f"{row[2]:.5f}", "evals/s": f"{rate:.1f}"}
                    )
                    bar.update(1)
        finally:
            if bar is not None:
                bar.close()

        complete = len(state.history) >= total
        if complete:
            np_save(rep_dir / "final_population.npy", ga.population)
            np_save(rep_dir / "final_fitness.npy", ga.fitness)
        return self._rep_summary(replication, rep_dir, state, complete)

    def _generation(self, ga: TruncationGA, state: _RepState) -> None:
        started = time.perf_counter()
        genes = ga.ask()
        ga.tell(self.evaluator.evaluate(genes))
        best = ga.best()
        best_genome = ga.population[best].copy()
        grasp = self._grasp_fraction(best_genome)
        fitness = ga.fitness
        wall = state.wall_s + (time.perf_counter() - started)
        state.history.append(
            (
                float(ga.generation),
                float(fitness[best]),
                float(fitness.mean()),
                float(fitness.min()),
                grasp,
                float(state.evaluations + len(genes)),
                wall,
            )
        )
        state.best_genomes.append(best_genome)

    def _grasp_fraction(self, genome: npt.NDArray[np.uint16]) -> float:
        key = genome.tobytes()
        if key not in self._grasp_cache:
            details = self.evaluator.evaluate_trials(genome[np.newaxis, :])
            steps = np.asarray(details["grasp_steps"], dtype=np.float64)
            # The best genome rarely changes; keep only the latest to bound memory.
            self._grasp_cache = {key: float(steps.sum() / (steps.size * self.scored_steps))}
        return self._grasp_cache[key]

    def _save_checkpoint(
        self, path: Path, ga: TruncationGA, state: _RepState, replication: int
    ) -> None:
        snapshot = ga.get_state()
        arrays: dict[str, Any] = {
            "format": np.array(CHECKPOINT_FORMAT),
            "config_sha256": np.array(self.config_sha256),
            "replication": np.array(replication),
            "population": snapshot.population,
            "fitness": snapshot.fitness,
            "generation": np.array(snapshot.generation),
            "rng_state": np.array(snapshot.rng_state_json),
            "history": np.array(state.history, dtype=np.float64).reshape(-1, len(HISTORY_COLUMNS)),
            "best_genomes": np.array(state.best_genomes, dtype=np.uint16).reshape(
                -1, self.evaluator.n_params
            ),
        }
        atomic_write(path, lambda handle: np.savez(handle, **arrays))

    def _load_checkpoint(self, path: Path, ga: TruncationGA, replication: int) -> _RepState:
        where = os.fspath(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                missing = [key for key in _CHECKPOINT_KEYS if key not in data.files]
                if missing:
                    raise CheckpointError(f"checkpoint {where!r} lacks {', '.join(missing)}")
                arrays = {key: data[key] for key in _CHECKPOINT_KEYS}
        except CheckpointError:
            raise
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
            raise CheckpointError(
                f"checkpoint {where!r} is corrupted or truncated: {exc}"
            ) from None
        if int(arrays["format"]) != CHECKPOINT_FORMAT:
            raise CheckpointError(f"checkpoint {where!r} has format {int(arrays['format'])}")
        if str(arrays["config_sha256"]) != self.config_sha256:
            raise CheckpointError(f"checkpoint {where!r} was written with another config")
        if int(arrays["replication"]) != replication:
            raise CheckpointError(
                f"checkpoint {where!r} belongs to replication {int(arrays['replication'])}"
            )
        generation = int(arrays["generation"])
        history = arrays["history"]
        best_genomes = arrays["best_genomes"]
        rows = generation + 1
        if (
            history.shape != (rows, len(HISTORY_COLUMNS))
            or best_genomes.shape != (rows, ga.n_params)
            or best_genomes.dtype != np.uint16
            or not np.isfinite(arrays["fitness"]).all()
        ):
            raise CheckpointError(f"checkpoint {where!r} is inconsistent (generation {generation})")
        try:
            ga.set_state(
                GAState(
                    population=arrays["population"],
                    fitness=arrays["fitness"],
                    generation=generation,
                    rng_state_json=str(arrays["rng_state"]),
                )
            )
        except (ValueError, TypeError, KeyError) as exc:
            raise CheckpointError(f"checkpoint {where!r} does not fit this run: {exc}") from None
        return _RepState(
            history=[tuple(float(x) for x in row) for row in history],
            best_genomes=[row.copy() for row in best_genomes],
        )

    def _write_logs(self, rep_dir: Path, state: _RepState) -> None:
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(HISTORY_COLUMNS)
        for row in state.history:
            writer.writerow(
                [
                    str(int(v)) if name in _INT_COLUMNS else repr(v)
                    for name, v in zip(HISTORY_COLUMNS, row)
                ]
            )
        atomic_write_text(rep_dir / "history.csv", buffer.getvalue())
        np_save(
            rep_dir / "best_genomes.npy",
            np.array(state.best_genomes, dtype=np.uint16).reshape(-1, self.evaluator.n_params),
        )

    def _rep_summary(
        self, replication: int, rep_dir: Path, state: _RepState, complete: bool
    ) -> dict[str, Any]:
        entry: dict[str, Any] = {
            "replication": replication,
            "dir": rep_dir.name,
            "complete": complete,
            "generations_done": len(state.history),
            "evaluations": state.evaluations,
            "wall_s": state.wall_s,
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
                best_grasp_fraction=last[4],
            )
        return entry


def np_save(path: Path, array: npt.NDArray[Any]) -> None:
    """``np.save`` through :func:`atomic_write`."""
    atomic_write(path, lambda handle: np.save(handle, array, allow_pickle=False))


def _summary(
    settings: EvolutionSettings, results: Sequence[Mapping[str, Any]], *, interrupted: bool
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
    }


# --- Ctrl-C and progress ----------------------------------------------------------------


class _StopOnSigint:
    """Within the block, the first SIGINT asks to stop at the next generation boundary;
    a second one raises KeyboardInterrupt as usual."""

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None
        self._installed = False

    def __enter__(self) -> _StopOnSigint:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)
            self._installed = True
        return self

    def _handle(self, signum: int, frame: Optional[FrameType]) -> None:
        self.requested = True
        signal.signal(signal.SIGINT, self._previous or signal.default_int_handler)

    def __exit__(self, *exc: object) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._previous or signal.default_int_handler)


def _progress_bar(enabled: bool, total: int, initial: int, desc: str) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit="gen", dynamic_ncols=True, leave=True)
