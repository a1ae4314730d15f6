"""A replication's checkpoint (``rep_XX/checkpoint.npz``) and a run's identity on resume.

The checkpoint holds the GA's state and the replication's history and best genomes after
its last finished generation, stamped with the layout's version, the run's digest (of its
config without the budget and the schedule: ``run_digest``) and the replication's index;
it is written atomically, and a checkpoint of another version, run or replication is
refused with a CheckpointError. A resumed run is identified by the config saved in its
directory (``resume_identity``).

It records the replication's ``evolution.trial_order`` (``trial_order``, which a resume
may change for the replications that start after it: ``SCHEDULE_KEYS``); a checkpoint
written before it did ran under the order of the config saved beside it. With
``"parent_weakest_first"`` (and ``early_stop``) it also holds the GA's per-trial fitness
(``trial_fitness``, optional on load): without it (a checkpoint written before that key
existed) the children of parents evaluated before the resume run their trials in trial
order, which changes none of the run's results.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np
import numpy.typing as npt

from prehension_rs import _toml
from prehension_rs._files import atomic_write
from prehension_rs._inputs import load_npz, read_text
from prehension_rs._native import Config, ConfigError
from prehension_rs.config import BUDGET_KEYS, SCHEDULE_KEYS, TRIAL_ORDERS, ConfigSource
from prehension_rs.errors import CheckpointError, a_kind, with_article
from prehension_rs.ga import GAState, TruncationGA
from prehension_rs.run_dir.history import (
    COLUMN,
    FIRST_LAYOUT,
    HISTORY_COLUMNS,
    HistoryLimits,
    check_rows,
    current_layout,
)
from prehension_rs.run_dir.origin import names_the_run

__all__ = [
    "CHECKPOINT_FORMAT",
    "RepState",
    "load_checkpoint",
    "restamp_checkpoint",
    "resume_identity",
    "save_checkpoint",
    "with_resumed_keys",
]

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

#: Keys a checkpoint may lack (written before they were added).
_OPTIONAL_KEYS = ("trial_fitness", "trial_order")


@dataclass
class RepState:
    """History and best genomes so far, kept in step with the checkpoint."""

    history: list[tuple[float, ...]] = field(default_factory=list)
    best_genomes: list[npt.NDArray[np.uint16]] = field(default_factory=list)
    #: The replication's ``evolution.trial_order``, set when it starts and kept to its end;
    #: None from a checkpoint written before checkpoints recorded it.
    trial_order: Optional[str] = None

    @property
    def evaluations(self) -> int:
        return int(self.history[-1][COLUMN["evaluations"]]) if self.history else 0

    @property
    def wall_s(self) -> float:
        return float(self.history[-1][COLUMN["wall_s"]]) if self.history else 0.0


def save_checkpoint(
    path: Path,
    ga: TruncationGA,
    state: RepState,
    *,
    config_sha256: str,
    replication: int,
) -> None:
    """Write replication ``replication``'s checkpoint (``ga``'s state, ``state``) to ``path``
    atomically."""
    snapshot = ga.get_state()
    arrays: dict[str, Any] = {
        "format": np.array(CHECKPOINT_FORMAT),
        "config_sha256": np.array(config_sha256),
        "replication": np.array(replication),
        "population": snapshot.population,
        "fitness": snapshot.fitness,
        "generation": np.array(snapshot.generation),
        "rng_state": np.array(snapshot.rng_state_json),
        "history": np.array(state.history, dtype=np.float64).reshape(-1, len(HISTORY_COLUMNS)),
        "best_genomes": np.array(state.best_genomes, dtype=np.uint16).reshape(-1, ga.n_params),
    }
    if snapshot.trial_fitness is not None:
        arrays["trial_fitness"] = snapshot.trial_fitness
    if state.trial_order is not None:
        arrays["trial_order"] = np.array(state.trial_order)
    atomic_write(path, lambda handle: np.savez(handle, **arrays))


def _read_checkpoint(path: Path) -> tuple[list[str], dict[str, npt.NDArray[Any]]]:
    """The names of the arrays in the checkpoint at ``path``, and those of them this layout
    knows; CheckpointError (one line naming the file) if it cannot be read."""
    try:
        return load_npz(
            path, (*_CHECKPOINT_KEYS, *_OPTIONAL_KEYS), what="checkpoint", error=CheckpointError
        )
    except OSError as exc:
        where = os.fspath(path)
        raise CheckpointError(f"cannot read checkpoint {where!r}: {exc.strerror or exc}") from None


def restamp_checkpoint(path: Path, digests: tuple[str, ...], *, trial_order: str) -> None:
    """Stamp the checkpoint at ``path`` with ``digests[0]`` and record its trial order in it
    (``trial_order``, the saved config's, where it records none: it ran under that config),
    if its stamp names the run of :func:`~prehension_rs.run_dir.origin.checkpoint_digests`
    ``digests`` but is not that one or it records no order: what a resume does before it
    rewrites the saved config (a larger budget, another order), so that every checkpoint
    still names the run under the new one. Nothing else changes; a checkpoint that is not
    one of the run's is left for :func:`load_checkpoint` to refuse."""
    _, loaded = _read_checkpoint(path)
    arrays: dict[str, Any] = dict(loaded)
    stamp = arrays.get("config_sha256")
    records = "trial_order" in arrays
    if stamp is None or stamp.shape != () or stamp.dtype.kind != "U":
        return
    if not names_the_run(str(stamp), digests, records_order=records):
        return
    if records and str(stamp) == digests[0]:
        return
    arrays.setdefault("trial_order", np.array(trial_order))
    arrays["config_sha256"] = np.array(digests[0])
    atomic_write(path, lambda handle: np.savez(handle, **arrays))


def load_checkpoint(
    path: Path,
    ga: TruncationGA,
    *,
    digests: tuple[str, ...],
    replication: int,
    limits: HistoryLimits,
) -> RepState:
    """Restore ``ga`` from the checkpoint at ``path`` and return the replication's state.

    CheckpointError (one line naming the file) if it is not a readable checkpoint of this
    layout, was written with another config (its stamp does not name the run of
    :func:`~prehension_rs.run_dir.origin.checkpoint_digests` ``digests``) or for another
    replication, or is inconsistent, its history included: a history that a run of
    ``limits`` does not write (:func:`~prehension_rs.run_dir.history.check_rows`) is
    refused, not written out again.
    A history of an older layout is brought to the current one.
    """
    where = os.fspath(path)
    files, loaded = _read_checkpoint(path)
    missing = [key for key in _CHECKPOINT_KEYS if key not in files]
    if missing:
        raise CheckpointError(f"checkpoint {where!r} lacks {', '.join(missing)}")
    arrays = {key: loaded[key] for key in _CHECKPOINT_KEYS}
    optional = {key: loaded[key] for key in _OPTIONAL_KEYS if key in loaded}
    fmt = _checkpoint_int(arrays, "format", where)
    if fmt != CHECKPOINT_FORMAT:
        raise CheckpointError(f"checkpoint {where!r} has format {fmt}")
    stamp = _checkpoint_text(arrays, "config_sha256", where)
    if not names_the_run(stamp, digests, records_order="trial_order" in optional):
        raise CheckpointError(f"checkpoint {where!r} was written with another config")
    saved_replication = _checkpoint_int(arrays, "replication", where)
    if saved_replication != replication:
        raise CheckpointError(f"checkpoint {where!r} belongs to replication {saved_replication}")
    generation = _checkpoint_int(arrays, "generation", where)
    history = arrays["history"]
    if history.dtype == np.float64:
        history = current_layout(history)
    best_genomes = arrays["best_genomes"]
    fitness = arrays["fitness"]
    rows = generation + 1
    if (
        history.shape != (rows, len(HISTORY_COLUMNS))
        or history.dtype != np.float64
        or best_genomes.shape != (rows, ga.n_params)
        or best_genomes.dtype != np.uint16
        or fitness.dtype != np.float64
        or not np.isfinite(fitness).all()
    ):
        raise CheckpointError(f"checkpoint {where!r} is inconsistent (generation {generation})")
    evaluations = history[:, COLUMN["evaluations"]]
    if not (np.isfinite(evaluations).all() and (evaluations >= 0).all()):
        raise CheckpointError(
            f"checkpoint {where!r} is inconsistent: its history's evaluations column holds "
            "a value that is not a finite count"
        )
    _check_history(history, where, limits)
    rng_state = _checkpoint_rng_state(arrays, where)
    trial_order = None
    if "trial_order" in optional:
        trial_order = _checkpoint_text(optional, "trial_order", where)
        if trial_order not in TRIAL_ORDERS:
            raise CheckpointError(
                f"checkpoint {where!r} does not fit this run: its trial_order "
                f"{trial_order[:40]!r} is none of {', '.join(TRIAL_ORDERS)}"
            )
    try:
        ga.set_state(
            GAState(
                population=arrays["population"],
                fitness=fitness,
                generation=generation,
                rng_state_json=rng_state,
                trial_fitness=optional.get("trial_fitness"),
            )
        )
    except (ValueError, TypeError, KeyError, AttributeError, OverflowError) as exc:
        raise CheckpointError(f"checkpoint {where!r} does not fit this run: {exc}") from None
    return RepState(
        history=[tuple(float(x) for x in row) for row in history],
        best_genomes=[row.copy() for row in best_genomes],
        trial_order=trial_order,
    )


def _check_history(history: npt.NDArray[np.float64], where: str, limits: HistoryLimits) -> None:
    """CheckpointError unless the checkpoint's history is one ``evolve`` writes: generations
    0, 1, 2, ..., the columns it always fills finite, and rows a run of ``limits`` writes
    (:func:`~prehension_rs.run_dir.history.check_rows`)."""
    generations = history[:, COLUMN["generation"]]
    if not np.array_equal(generations, np.arange(history.shape[0])):
        raise CheckpointError(
            f"checkpoint {where!r} is inconsistent: its history's generations are not 0, 1, 2, ..."
        )
    for name in FIRST_LAYOUT:
        column = history[:, COLUMN[name]]
        if not np.isfinite(column).all():
            row = int(np.flatnonzero(~np.isfinite(column))[0])
            raise CheckpointError(
                f"checkpoint {where!r} is inconsistent: its history's row {row} has "
                f"{name} = {float(column[row])!r}, not a finite number"
            )
    rows = [dict(zip(HISTORY_COLUMNS, (float(x) for x in row))) for row in history]
    refused = check_rows(
        rows, lambda i: f"checkpoint {where!r} is inconsistent: its history's row {i}", limits
    )
    if refused:
        raise CheckpointError(refused)


def _checkpoint_int(arrays: Mapping[str, npt.NDArray[Any]], key: str, where: str) -> int:
    """A checkpoint's scalar integer ``key``; CheckpointError if it is not one."""
    value = arrays[key]
    if value.shape != () or value.dtype.kind not in "iu":
        raise CheckpointError(
            f"checkpoint {where!r} is not a checkpoint of this program: its {key!r} is "
            f"{with_article(value.dtype)} array of shape {value.shape}, not an integer"
        )
    return int(value)


def _checkpoint_text(arrays: Mapping[str, npt.NDArray[Any]], key: str, where: str) -> str:
    """A checkpoint's scalar string ``key``; CheckpointError if it is not one."""
    value = arrays[key]
    if value.shape != () or value.dtype.kind != "U":
        raise CheckpointError(
            f"checkpoint {where!r} is not a checkpoint of this program: its {key!r} is "
            f"{with_article(value.dtype)} array of shape {value.shape}, not a string"
        )
    return str(value)


#: The longest ``rng_state`` read (a PCG64 state is about 200 characters).
_MAX_RNG_STATE_CHARS = 4096


def _checkpoint_rng_state(arrays: Mapping[str, npt.NDArray[Any]], where: str) -> str:
    """The checkpoint's generator state as JSON text; CheckpointError unless it is a short
    JSON object of names, strings and integers in [0, 2**128), at most 3 levels deep."""
    text = _checkpoint_text(arrays, "rng_state", where)
    problem = None
    if len(text) > _MAX_RNG_STATE_CHARS:
        problem = f"is {len(text)} characters long (at most {_MAX_RNG_STATE_CHARS})"
    else:
        try:
            problem = _rng_state_problem(json.loads(text), depth=1)
        except (ValueError, RecursionError) as exc:
            problem = f"is not JSON ({type(exc).__name__})"
    if problem is not None:
        raise CheckpointError(
            f"checkpoint {where!r} does not fit this run: its rng_state {problem}"
        )
    return text


def _rng_state_problem(value: Any, *, depth: int) -> Optional[str]:
    if not isinstance(value, dict):
        return "is not a JSON object"
    if depth > 3:
        return "is nested more than 3 levels deep"
    for key, item in value.items():
        if isinstance(item, dict):
            found = _rng_state_problem(item, depth=depth + 1)
            if found is not None:
                return found
        elif isinstance(item, bool) or not isinstance(item, (int, str)):
            return f"holds {a_kind(item)} {str(item)[:40]!r} at {key!r}"
        elif isinstance(item, int) and not 0 <= item < 1 << 128:
            return f"holds {key!r} = {str(item)[:40]}, outside [0, 2**128)"
    return None


def resume_identity(saved_path: Path, resolved: ConfigSource) -> str:
    """The config text that identifies a resumed run in its checkpoints: the one saved at
    ``saved_path`` (the run directory's ``config.toml``), when it asks for what ``resolved``
    (the config of the resume) asks for.

    A config saved by an older version that lacks keys added since resumes when the current
    schema's defaults for them (which keep the old behaviour) are what is asked for now.
    RunDirError is the caller's (no saved config); CheckpointError if it cannot be read as
    TOML, ConfigError if it is no longer valid or differs (naming the first difference) in
    any key but the budget (``BUDGET_KEYS``, which may only grow) and the schedule
    (``SCHEDULE_KEYS``).
    """
    try:
        saved = read_text(saved_path, what="config", error=CheckpointError)
        _toml.loads(saved)  # not TOML: a CheckpointError here, not a ConfigError below
    except (OSError, UnicodeDecodeError, _toml.TOMLDecodeError) as exc:
        raise CheckpointError(f"cannot read {os.fspath(saved_path)!r}: {exc}") from None
    try:
        completed = Config(saved).to_dict()
    except ConfigError as exc:
        raise ConfigError(
            f"the config saved in {os.fspath(saved_path)!r} is not valid for this version: {exc}"
        ) from None
    now = Config(resolved).to_dict()
    difference = _first_difference(_without_resumed_keys(completed), _without_resumed_keys(now))
    if difference is not None:
        raise ConfigError(
            f"the config differs from the one saved in {os.fspath(saved_path)!r} "
            f"({difference}); resume with the settings of the original run"
        )
    for key in BUDGET_KEYS:
        before, after = completed["evolution"][key], now["evolution"][key]
        if after < before:
            raise ConfigError(
                f"evolution.{key} can only grow on a resume: saved {before}, now {after}"
            )
    return saved


def with_resumed_keys(saved: str, resolved: ConfigSource) -> str:
    """``saved`` (a run's config text) with the ``BUDGET_KEYS`` and ``SCHEDULE_KEYS`` of
    ``resolved``: the config of an extended or rescheduled run (``saved`` itself where
    they are the same)."""
    doc, now = _toml.loads(saved), Config(resolved).get("evolution")
    before = Config(saved).get("evolution")  # with the defaults of keys it lacks
    evolution = doc.setdefault("evolution", {})
    changed = {k: now[k] for k in _RESUMED_KEYS if before[k] != now[k]}
    if not changed:
        return saved
    evolution.update(changed)
    return _toml.dumps(doc)


#: The ``[evolution]`` keys a resume may change.
_RESUMED_KEYS = (*BUDGET_KEYS, *SCHEDULE_KEYS)


def _without_resumed_keys(resolved: Mapping[str, Any]) -> dict[str, Any]:
    evolution = {k: v for k, v in resolved["evolution"].items() if k not in _RESUMED_KEYS}
    return {**resolved, "evolution": evolution}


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
