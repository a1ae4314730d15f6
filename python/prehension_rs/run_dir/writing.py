"""A run directory opened for writing (``evolve``): a fresh start or a resume under the run's
lock, each replication's files after every generation, and the summary."""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
import numpy.typing as npt

from prehension_rs._files import (
    atomic_write,
    atomic_write_text,
    check_out_path,
    remove_stale_temporaries,
)
from prehension_rs._inputs import read_text
from prehension_rs._native import Config
from prehension_rs.config import EvolutionSettings
from prehension_rs.errors import CheckpointError, RunDirError
from prehension_rs.ga import TruncationGA
from prehension_rs.run_dir.checkpoint import (
    RepState,
    load_checkpoint,
    restamp_checkpoint,
    resume_identity,
    save_checkpoint,
    with_resumed_keys,
)
from prehension_rs.run_dir.history import HistoryLimits, history_text
from prehension_rs.run_dir.layout import (
    BEST_GENOMES_FILE,
    CHECKPOINT_FILE,
    CONFIG_FILE,
    FINAL_FITNESS_FILE,
    FINAL_POPULATION_FILE,
    HISTORY_FILE,
    LOCK_FILE,
    SUMMARY_FILE,
    enclosing_run,
    holds_results,
    rep_dir_name,
    rep_dirs,
    replication_indices,
)
from prehension_rs.run_dir.lock import DirectoryLock, own_subdir
from prehension_rs.run_dir.origin import (
    Origin,
    checkpoint_digests,
    read_origin,
    read_source,
    remove_origin,
    write_origin,
)
from prehension_rs.run_dir.summary import replication_entry, run_summary

__all__ = ["Replication", "RunWriter", "np_save", "out_dir_path", "saved_config"]


def out_dir_path(out_dir: Union[str, os.PathLike[str]], *, resume: bool) -> Path:
    """``out_dir`` as a Path (see :func:`~prehension_rs._files.check_out_path`); RunDirError
    on a resume if it holds no ``config.toml``."""
    out = check_out_path(out_dir, "--out")
    if resume:
        _check_saved_config(out)
    return out


def _check_saved_config(out: Path) -> None:
    """RunDirError unless ``out`` has a ``config.toml`` to resume, naming what is there
    instead (a directory is not "no config.toml")."""
    saved = out / CONFIG_FILE
    if saved.is_file():
        return
    if saved.exists() or saved.is_symlink():
        raise RunDirError(
            f"cannot resume {os.fspath(out)!r}: {os.fspath(saved)!r} is not a file, not a "
            "config.toml written by evolve"
        )
    raise RunDirError(f"nothing to resume in {os.fspath(out)!r}: it has no config.toml")


def saved_config(out: Path) -> str:
    """The config text saved in a run directory: what a resume's config and options apply
    to."""
    path = out / CONFIG_FILE
    try:
        return read_text(path, what="config", error=CheckpointError)
    except (OSError, UnicodeDecodeError) as exc:
        raise CheckpointError(f"cannot read {os.fspath(path)!r}: {exc}") from None


def np_save(path: Path, array: npt.NDArray[Any]) -> None:
    """``np.save`` through :func:`~prehension_rs._files.atomic_write`."""
    atomic_write(path, lambda handle: np.save(handle, array, allow_pickle=False))


@dataclass
class Replication:
    """One replication in progress: its GA (with its own generator), state and directory."""

    index: int
    dir: Path
    ga: TruncationGA
    state: RepState

    @property
    def checkpoint(self) -> Path:
        return self.dir / CHECKPOINT_FILE


class RunWriter:
    """A run directory that this process writes, under its lock (:meth:`open`): its
    identity in its checkpoints, its replications' files and its summary."""

    def __init__(
        self,
        path: Path,
        *,
        identity: str,
        origin: Optional[Origin],
        resume: bool,
        created: bool,
    ) -> None:
        self.path = path
        self.origin = origin
        self.resume = resume
        self._created = created
        #: The digests that name the run in its checkpoints (the one stamped now first,
        #: then older versions'); when a resume rewrote the config, the checkpoints were
        #: restamped first (:func:`_prepare`).
        self._digests = checkpoint_digests(identity, origin)
        self.config_sha256 = self._digests[0]
        #: The trial order of the replications that start now, and of those whose
        #: checkpoints record none (written by an older version under this config).
        self.trial_order = str(Config(identity).get("evolution")["trial_order"])
        #: What the run's evaluations can log: what its checkpoints' histories may hold.
        self.limits = HistoryLimits.of(Config(identity))

    @classmethod
    def open(
        cls,
        stack: contextlib.ExitStack,
        out: Path,
        resolved: Config,
        *,
        resume: bool,
        from_run: Union[str, os.PathLike[str], None],
        from_replication: int,
        population: int,
        n_params: int,
        new_ga: Optional[Callable[[int], TruncationGA]] = None,
    ) -> RunWriter:
        """Open ``out`` for a fresh start or a resume of the run of config ``resolved``,
        under its lock (held until ``stack`` closes).

        A fresh start refuses a directory that holds results and writes the origin (read
        from ``from_run``, if given) and the config; a resume checks the saved origin and
        config (``resume_identity``), and writes the larger budget of an extended run or
        the new trial order of a rescheduled one into its ``config.toml``, once every
        checkpoint is restamped for it. Both first remove the temporaries of killed writes.
        With ``new_ga`` (replication index -> its GA, seeded), a resume first loads every
        replication's checkpoint into one (:func:`_saved_state`): a checkpoint that cannot
        be resumed stops it before anything is restamped or rewritten.
        """
        shape = {"population": population, "n_params": n_params}
        origin = None
        if from_run is not None and not resume:  # before anything is written
            origin = read_source(from_run, from_replication, **shape)
        if not resume and holds_results(out):  # before the lock: nothing is created
            _refuse_results(out)
        inside = enclosing_run(out)
        if inside is not None:
            raise RunDirError(
                f"--out {os.fspath(out)!r} is inside the run directory {os.fspath(inside)!r}: "
                "its files would mix with that run's; choose a directory outside it"
            )
        created = not out.exists()
        out.mkdir(parents=True, exist_ok=True)
        # Held until the run returns: what this process checks below stays true.
        stack.enter_context(DirectoryLock(out / LOCK_FILE, what="run"))
        # The config before the evaluator: a run killed during a slow backend start-up (a
        # Ray cluster) resumes, and config.toml alone is no result (a fresh start reuses it).
        if resume:  # before anything is written
            _check_saved_config(out)
            origin = read_origin(out, **shape)
            _check_resumed_origin(out, origin, from_run, from_replication)
        summary = out / SUMMARY_FILE  # written last: checked before any work
        if summary.exists() and not summary.is_file() and not summary.is_symlink():
            raise RunDirError(
                f"{os.fspath(summary)!r} is not a file: evolve writes the run's summary "
                "there; remove it, or choose another directory"
            )
        identity = _prepare(out, resolved, resume=resume, origin=origin, new_ga=new_ga)
        return cls(out, identity=identity, origin=origin, resume=resume, created=created)

    @contextlib.contextmanager
    def undone_on_failure(self) -> Iterator[None]:
        """Within the block, an exception (a backend that fails: a cluster that does not
        answer) leaves a fresh start's directory as it was; only a kill leaves the config,
        to resume from."""
        try:
            yield
        except Exception:
            if not self.resume:
                self._undo_fresh_start()
            raise

    def _undo_fresh_start(self) -> None:
        """Remove what a fresh start wrote: its config and origin, then (still holding it)
        its lock, then the directory itself if the start created it and it is empty."""
        with contextlib.suppress(FileNotFoundError):
            (self.path / CONFIG_FILE).unlink()
        remove_origin(self.path)
        if self._created:
            with contextlib.suppress(OSError):
                (self.path / LOCK_FILE).unlink()
                self.path.rmdir()

    def open_replication(self, index: int, ga: TruncationGA, *, generations: int) -> Replication:
        """Replication ``index`` with ``ga`` (its generator seeded), from its checkpoint on
        a resume (its history rewritten from it, its own trial order kept), else from
        generation 0 under the run's trial order."""
        rep_dir = own_subdir(self.path / rep_dir_name(index))
        rep = Replication(index, rep_dir, ga, RepState(trial_order=self.trial_order))
        state = self.saved_state(index, ga)
        if state is not None:
            rep.state = state
            if rep.state.trial_order is None:  # ran under the saved config, this one
                rep.state.trial_order = self.trial_order
            self._write_logs(rep)
            if len(rep.state.history) < generations:  # the final files of a shorter budget
                for name in (FINAL_POPULATION_FILE, FINAL_FITNESS_FILE):
                    with contextlib.suppress(FileNotFoundError):
                        (rep_dir / name).unlink()
        # No checkpoint and no history: the replication had not finished its first
        # generation (or had not started), so it starts from generation 0.
        return rep

    def saved_state(self, index: int, ga: TruncationGA) -> Optional[RepState]:
        """On a resume, replication ``index``'s state from its checkpoint, ``ga`` restored
        from it (:func:`_saved_state`); None on a fresh start."""
        if not self.resume:
            return None
        return _saved_state(self.path, index, ga, self._digests, self.limits)

    def save_generation(self, rep: Replication) -> None:
        """``rep``'s files after a generation: its checkpoint first, then its logs."""
        save_checkpoint(
            rep.checkpoint,
            rep.ga,
            rep.state,
            config_sha256=self.config_sha256,
            replication=rep.index,
        )
        self._write_logs(rep)

    def _write_logs(self, rep: Replication) -> None:
        """``history.csv`` and ``best_genomes.npy`` of ``rep``, from its state."""
        atomic_write_text(rep.dir / HISTORY_FILE, history_text(rep.state.history))
        np_save(
            rep.dir / BEST_GENOMES_FILE,
            np.array(rep.state.best_genomes, dtype=np.uint16).reshape(-1, rep.ga.n_params),
        )

    def finish_replication(
        self, rep: Replication, *, complete: bool, n_trials: int
    ) -> dict[str, Any]:
        """``rep``'s final population and fitness if it is ``complete``; its entry in the
        summary's ``results``."""
        if complete:
            np_save(rep.dir / FINAL_POPULATION_FILE, rep.ga.population)
            np_save(rep.dir / FINAL_FITNESS_FILE, rep.ga.fitness)
        return replication_entry(rep.index, rep.dir.name, rep.state, complete, n_trials)

    def write_summary(
        self,
        settings: EvolutionSettings,
        results: Sequence[Mapping[str, Any]],
        *,
        interrupted: bool,
    ) -> dict[str, Any]:
        """Write ``summary.json`` of the run and return it."""
        summary = run_summary(settings, results, interrupted=interrupted, origin=self.origin)
        atomic_write_text(self.path / SUMMARY_FILE, json.dumps(summary, indent=2) + "\n")
        return summary


def _refuse_results(out: Path) -> None:
    found = holds_results(out)
    raise RunDirError(
        f"--out {os.fspath(out)!r} already holds results ({', '.join(found[:3])}); "
        "pass --resume to continue that run, or choose another directory"
    )


def _saved_state(
    out: Path,
    index: int,
    ga: TruncationGA,
    digests: tuple[str, ...],
    limits: HistoryLimits,
) -> Optional[RepState]:
    """Replication ``index``'s state from its checkpoint in ``out``, ``ga`` restored from
    it; None if it has no checkpoint and no history either (it starts from generation 0).
    CheckpointError if the checkpoint cannot be resumed, or is missing beside a history.
    Nothing is written."""
    rep_dir = out / rep_dir_name(index)
    checkpoint = rep_dir / CHECKPOINT_FILE
    if checkpoint.exists():
        return load_checkpoint(checkpoint, ga, digests=digests, replication=index, limits=limits)
    if (rep_dir / HISTORY_FILE).exists():
        raise CheckpointError(
            f"cannot resume: {os.fspath(checkpoint)!r} is missing but {rep_dir.name} has a history"
        )
    return None


def _prepare(
    out: Path,
    resolved: Config,
    *,
    resume: bool,
    origin: Optional[Origin],
    new_ga: Optional[Callable[[int], TruncationGA]] = None,
) -> str:
    """Check ``out`` (under its lock) for a fresh start or a resume; clean up after kills.

    Returns the config text that identifies the run in its checkpoints: on a resume the
    saved ``config.toml`` (of the run of ``origin``), with the larger budget or the new trial
    order of ``resolved`` written into it when they change, after every checkpoint is
    restamped for it (:func:`~prehension_rs.run_dir.checkpoint.restamp_checkpoint`, each
    with the order it ran under); on a fresh start ``resolved``, then saved. A config saved
    by an older version that lacks keys added since resumes as ``resume_identity`` says. A
    fresh start writes its ``origin`` (or removes a stale one) before its config.
    """
    saved_path = out / CONFIG_FILE
    if resume:
        saved = resume_identity(saved_path, resolved)
        for rep_dir in rep_dirs(out):  # before any replication resumes
            own_subdir(rep_dir)
        remove_stale_temporaries([out, *rep_dirs(out)])
        if new_ga is not None:  # every checkpoint, before any is restamped or run
            # The stamp restamping writes is the saved config's current one (its budget and
            # schedule are not in it), so these digests name every checkpoint of the run.
            digests, limits = checkpoint_digests(saved, origin), HistoryLimits.of(Config(saved))
            for index in replication_indices(out):
                _saved_state(out, index, new_ga(index), digests, limits)
        identity = with_resumed_keys(saved, resolved)
        if identity != saved:  # extended, or rescheduled for the replications to come
            # A kill in between leaves checkpoints that name the run under either config.
            digests = checkpoint_digests(saved, origin)
            order = str(Config(saved).get("evolution")["trial_order"])
            for rep_dir in rep_dirs(out):
                if (rep_dir / CHECKPOINT_FILE).is_file():
                    restamp_checkpoint(rep_dir / CHECKPOINT_FILE, digests, trial_order=order)
            atomic_write_text(saved_path, identity)
        return identity
    if holds_results(out):  # again under the lock: another process may have started
        _refuse_results(out)
    remove_stale_temporaries([out, *rep_dirs(out)])
    if origin is None:
        remove_origin(out)
    else:
        write_origin(out, origin)
    text = resolved.to_toml()
    atomic_write_text(saved_path, text)
    return text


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
