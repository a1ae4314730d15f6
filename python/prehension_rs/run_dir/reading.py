"""A run directory opened for reading (the analysis commands, study, report): its config,
replications, histories and best genomes, checked against what ``evolve`` wrote."""

from __future__ import annotations

import csv
import io
import os
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Union

import numpy as np
import numpy.typing as npt

from prehension_rs import _toml
from prehension_rs._files import check_path
from prehension_rs._inputs import load_npy, load_npz, read_text
from prehension_rs._native import Config, Evaluator
from prehension_rs.config import TRIAL_ORDERS, override_list
from prehension_rs.errors import RunDirError, with_article
from prehension_rs.run_dir.history import HistoryLimits, check_rows, read_history
from prehension_rs.run_dir.layout import (
    BEST_GENOMES_FILE,
    CHECKPOINT_FILE,
    CONFIG_FILE,
    HISTORY_FILE,
    ORIGIN_FILE,
    REP_DIR,
    rep_dir_name,
    replication_indices,
)
from prehension_rs.run_dir.origin import (
    checkpoint_digests,
    names_the_run,
    recorded_population_sha256,
)

__all__ = ["RunData", "best_replication", "load_genome", "open_run"]

#: How many times :meth:`RunData.champion` reads a replication's history and best genomes
#: before it refuses them as not written together, and the seconds between two reads: a
#: generation's two files are written a few milliseconds apart.
_READS = 3
_REREAD_S = 0.1

#: The columns of a history.csv that the analysis reads.
_HISTORY_NEEDS = ("generation", "best", "mean", "worst")


@dataclass(frozen=True)
class RunData:
    """A run directory as saved by ``evolve``: its resolved config and its replications."""

    path: Path
    #: The resolved config (``config.toml`` with any ``--set`` overrides applied).
    config: Config
    #: Indices of the replications with a ``rep_XX`` directory, ascending.
    replications: tuple[int, ...]
    #: Genes per genome under :attr:`config`.
    n_params: int
    #: Trials of an evaluation under :attr:`config`.
    n_trials: int
    #: What the evaluations the histories logged could log: those of the saved
    #: ``config.toml``, whatever overrides :attr:`config` has.
    limits: HistoryLimits

    def rep_dir(self, replication: int) -> Path:
        """The directory of one replication."""
        return self.path / rep_dir_name(replication)

    def _known(self, replication: object) -> int:
        """``replication`` if it is one of :attr:`replications`; RunDirError otherwise."""
        if (
            isinstance(replication, (int, np.integer))
            and not isinstance(replication, bool)
            and int(replication) in self.replications
        ):
            return int(replication)
        have = ", ".join(str(r) for r in self.replications) or "none"
        raise RunDirError(
            f"{os.fspath(self.path)!r} has no replication {replication!r} (has: {have})"
        )

    def history(self, replication: int) -> dict[str, npt.NDArray[np.float64]]:
        """The replication's ``history.csv`` as columns (empty arrays if it has no rows).
        RunDirError if it is not there: not yet (it is written after the first generation's
        checkpoint), or lost, when the ``best_genomes.npy`` written after it is there; and
        if a row holds what no evaluation of the run gives (its saved config's trials and
        scored steps, :attr:`limits`;
        :func:`~prehension_rs.run_dir.history.check_rows`)."""
        replication = self._known(replication)
        path = self.rep_dir(replication) / HISTORY_FILE
        if not path.is_file():
            if path.exists() or path.is_symlink():
                raise RunDirError(
                    f"{os.fspath(path)!r} is not a file: not a history.csv written by evolve"
                )
            if (self.rep_dir(replication) / BEST_GENOMES_FILE).exists():
                raise RunDirError(
                    f"{os.fspath(path)!r} is missing beside {BEST_GENOMES_FILE}: replication "
                    f"{replication}'s history was removed or lost; restore it, or open another "
                    "run"
                )
            raise RunDirError(
                f"{os.fspath(path)!r} does not exist: replication {replication} has no history yet"
            )
        try:
            text = read_text(path, what="history", error=RunDirError)
            header = next(csv.reader(io.StringIO(text, newline="")), [])
            rows = read_history(path)
        except OSError as exc:
            raise RunDirError(f"cannot read {os.fspath(path)!r}: {exc.strerror or exc}") from None
        except (TypeError, ValueError, UnicodeDecodeError, csv.Error):
            raise RunDirError(f"{os.fspath(path)!r} is not a history.csv") from None
        missing = [name for name in _HISTORY_NEEDS if name not in header]
        if missing:
            raise RunDirError(
                f"{os.fspath(path)!r} is not a history.csv of evolve: it lacks the columns "
                f"{', '.join(missing)} (has: {', '.join(header) or 'no header'})"
            )
        shown = repr(os.fspath(path))
        refused = check_rows(rows, lambda i: f"{shown} line {i + 2}", self.limits)
        if refused:
            raise RunDirError(refused)
        names = rows[0].keys() if rows else _HISTORY_NEEDS
        return {k: np.array([r[k] for r in rows], dtype=np.float64) for k in names}

    def champion(
        self,
        replication: int,
        history: Optional[dict[str, npt.NDArray[np.float64]]] = None,
    ) -> tuple[dict[str, npt.NDArray[np.float64]], npt.NDArray[np.uint16]]:
        """The replication's history (:meth:`history`) and the best genome of its last
        generation, of the same generation: ``best_genomes.npy`` holds one row per
        generation, written after ``history.csv``, so a run being written (or killed between
        the two) may hold one more row in either (or a first history row and no best genome
        yet); both are cut to the generations they share. RunDirError if they differ by
        more, or there is no best genome, after :data:`_READS` reads :data:`_REREAD_S`
        apart (not written together, or a run of very short generations still being
        written); at once if the best genomes are missing beside a longer history (lost,
        not yet to be written). ``history``: the replication's :meth:`history`, already
        read (the first read pairs it; later ones read it again)."""
        replication = self._known(replication)
        path = self.rep_dir(replication) / BEST_GENOMES_FILE
        for attempt in range(_READS):  # read again, if a generation was being written
            if attempt:
                time.sleep(_REREAD_S)
            if history is None or attempt:
                history = self.history(replication)
            genomes = self._genome_rows(path) if path.exists() or path.is_symlink() else None
            logged, saved = len(history["best"]), 0 if genomes is None else genomes.shape[0]
            if abs(logged - saved) <= 1 and min(logged, saved) > 0:
                break
            if genomes is None and logged > 1:
                raise RunDirError(
                    f"{os.fspath(path)!r} does not exist but {HISTORY_FILE} has {logged} "
                    "generations: it was lost; resume the run (it rewrites it from its "
                    "checkpoint), or restore it"
                )
        else:
            if genomes is None:
                raise _no_best_genome(path)
            raise RunDirError(
                f"{os.fspath(path)!r} holds {saved} generations' best genomes but "
                f"{HISTORY_FILE} {logged}: not written together by evolve (or still being "
                "written: try again); resume the run (it rewrites both from its checkpoint), "
                "or restore them"
            )
        assert genomes is not None
        shared = min(logged, saved)
        return {k: v[:shared] for k, v in history.items()}, np.ascontiguousarray(
            genomes[shared - 1]
        )

    def histories(self) -> dict[int, dict[str, npt.NDArray[np.float64]]]:
        """The history of every replication with at least one generation in it, by index.
        One whose ``history.csv`` is not there yet (it is written after the first
        generation's checkpoint) is left out; one whose ``best_genomes.npy`` (written after
        it) is there without it lost its history, a RunDirError: a damaged run is never
        shown as a smaller one."""
        out = {}
        for rep in self.replications:
            path = self.rep_dir(rep) / HISTORY_FILE
            if (
                not (path.exists() or path.is_symlink())
                and not (self.rep_dir(rep) / BEST_GENOMES_FILE).exists()
            ):
                continue  # not yet; a lost history is history's error
            history = self.history(rep)
            if history["best"].size:
                out[rep] = history
        return out

    def trial_order(self, replication: int) -> str:
        """The ``evolution.trial_order`` replication ``replication`` ran under: the one its
        checkpoint records, else (a checkpoint of an older version, or none yet) the
        config's."""
        checkpoint = self.rep_dir(self._known(replication)) / CHECKPOINT_FILE
        if checkpoint.is_file():
            _, arrays = load_npz(checkpoint, ("trial_order",), what="checkpoint", error=RunDirError)
            value = arrays.get("trial_order")
            if value is not None:
                text = str(value) if value.shape == () and value.dtype.kind == "U" else None
                if text not in TRIAL_ORDERS:
                    array = f"{with_article(value.dtype)} array"
                    shown = repr(text[:40]) if text is not None else array
                    raise RunDirError(
                        f"checkpoint {os.fspath(checkpoint)!r} records the trial order "
                        f"{shown}, none of {', '.join(TRIAL_ORDERS)}"
                    )
                return str(text)
        return str(self.config.get("evolution.trial_order"))

    def best_genome(self, replication: int) -> npt.NDArray[np.uint16]:
        """The best genome of the last generation saved for ``replication`` (to pair it
        with that generation's history row, :meth:`champion`)."""
        path = self.rep_dir(self._known(replication)) / BEST_GENOMES_FILE
        genome: npt.NDArray[np.uint16] = self._genome_rows(path)[-1].copy()
        return genome

    def _genome_rows(self, path: Path) -> npt.NDArray[np.uint16]:
        """A ``best_genomes.npy``: one row of :attr:`n_params` genes per generation."""
        if not (path.exists() or path.is_symlink()):
            raise _no_best_genome(path)
        array = _genome_array(path)
        if array.shape[-1] != self.n_params:
            raise RunDirError(
                f"{os.fspath(path)!r} holds genomes of {array.shape[-1]} genes but the config "
                f"needs {self.n_params}: it was made by an incompatible config"
            )
        if array.ndim != 2:
            raise RunDirError(
                f"{os.fspath(path)!r} holds one genome, not a row per generation: not a "
                f"{BEST_GENOMES_FILE} written by evolve"
            )
        return array

    def genome_file(self, path: Union[str, os.PathLike[str]]) -> npt.NDArray[np.uint16]:
        """One genome from a ``.npy`` file (see :func:`load_genome`), checked against the
        config: RunDirError if it has not :attr:`n_params` genes."""
        genome = load_genome(path)
        if genome.shape != (self.n_params,):
            raise RunDirError(
                f"{os.fspath(path)!r} holds genomes of {genome.shape[-1]} genes but the config "
                f"needs {self.n_params}: it was made by an incompatible config"
            )
        return genome


def _no_best_genome(path: Path) -> RunDirError:
    """The error for a replication's ``best_genomes.npy`` not written yet."""
    return RunDirError(f"{os.fspath(path)!r} does not exist: no best genome yet")


def open_run(
    run_dir: Union[str, os.PathLike[str]], overrides: Iterable[str] | None = ()
) -> RunData:
    """Open a run directory; ``overrides`` (``section.key=value``) apply over its config.

    RunDirError if the directory or its ``config.toml`` is missing; ConfigError for a bad
    override or a saved config that the current schema rejects.
    """
    path = check_path(run_dir, "run directory")
    if not path.is_dir():
        shown = os.fspath(path)
        if path.exists():
            raise RunDirError(f"run directory {shown!r} is not a directory")
        raise RunDirError(f"run directory {shown!r} does not exist")
    saved = path / CONFIG_FILE
    if not saved.is_file():
        raise RunDirError(f"{os.fspath(path)!r} is not a run directory: it has no config.toml")
    try:
        text = read_text(saved, what="config", error=RunDirError)
        _toml.loads(text)  # the checkpoints' digests are of the saved values
    except UnicodeDecodeError as exc:
        raise RunDirError(
            f"{os.fspath(saved)!r} is not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at "
            f"offset {exc.start}): not a config.toml written by evolve"
        ) from None
    except _toml.TOMLDecodeError as exc:
        raise RunDirError(f"{os.fspath(saved)!r} is not valid TOML: {exc}") from None
    _check_against_checkpoints(path, text)
    config = Config.from_layers([(os.fspath(saved), text)], override_list(overrides))
    replications = replication_indices(path)
    stray = sorted(e.name for e in path.iterdir() if REP_DIR.match(e.name) and not e.is_dir())
    if stray:
        raise RunDirError(
            f"{os.fspath(path / stray[0])!r} is not a directory: not a replication written by "
            "evolve; move it away, or open another run"
        )
    # What the run wrote, under its saved config (--set evolution.replications=1 changes
    # neither its replications nor what its histories may hold).
    own = Config(text) if overrides else config
    budget = int(own.get("evolution.replications"))
    beyond = [rep for rep in replications if rep >= budget]
    if beyond:
        raise RunDirError(
            f"{os.fspath(path / rep_dir_name(beyond[0]))!r} is beyond the run's "
            f"{budget} replications (evolution.replications in its config.toml): not a "
            "replication evolve wrote here; move it away, or open another run"
        )
    evaluator = Evaluator(config, 1)
    return RunData(
        path=path,
        config=config,
        replications=replications,
        n_params=evaluator.n_params,
        n_trials=evaluator.n_trials,
        limits=HistoryLimits.of(own),
    )


def _check_against_checkpoints(path: Path, saved: str) -> None:
    """RunDirError unless every replication's checkpoint was written with the config saved
    in ``path`` (the digest ``evolve`` stamps, as a resume checks it): an emptied, truncated
    or edited ``config.toml`` would otherwise be read with defaults filled in; and for the
    replication whose directory holds it (``rep_01`` moved to ``rep_00`` would show one
    replication's results as another's)."""
    population = recorded_population_sha256(path)
    digests = checkpoint_digests(saved, population)
    files = CONFIG_FILE if population is None else f"{CONFIG_FILE} and {ORIGIN_FILE}"
    for entry in sorted(path.iterdir(), key=lambda e: e.name):
        checkpoint = entry / CHECKPOINT_FILE
        if not (REP_DIR.match(entry.name) and entry.is_dir() and checkpoint.is_file()):
            continue
        _, arrays = load_npz(
            checkpoint,
            ("config_sha256", "trial_order", "replication"),
            what="checkpoint",
            error=RunDirError,
        )
        found = REP_DIR.match(entry.name)
        stamped = arrays.get("replication")
        if found and (
            stamped is None
            or stamped.shape != ()
            or stamped.dtype.kind not in "iu"
            or int(stamped) != int(found.group(1))
        ):
            shown = "none" if stamped is None or stamped.shape != () else str(stamped)[:20]
            raise RunDirError(
                f"{os.fspath(checkpoint)!r} belongs to replication {shown}, not "
                f"{int(found.group(1))}: replication directories moved or copied between "
                "runs; put them back, or open another run"
            )
        stamp = arrays.get("config_sha256")
        if (
            stamp is None
            or stamp.shape != ()
            or not names_the_run(str(stamp), digests, records_order="trial_order" in arrays)
        ):
            raise RunDirError(
                f"{os.fspath(path / CONFIG_FILE)!r} is not the config "
                f"{os.fspath(checkpoint)!r} was written with (edited, emptied or from another "
                "run?): restore it, or open another run"
                if population is None
                else f"{files} of {os.fspath(path)!r} are not the config and origin "
                f"{os.fspath(checkpoint)!r} was written with (edited, emptied or from another "
                "run?): restore them, or open another run"
            )


def best_replication(run: RunData) -> int:
    """The replication whose last saved best genome has the highest fitness (the first of
    equals; its F as logged in its own generation's row, :meth:`RunData.champion`);
    RunDirError if no replication has a best genome yet."""
    best, which = -np.inf, None
    for rep in run.replications:
        path = run.rep_dir(rep) / BEST_GENOMES_FILE
        if path.exists() or path.is_symlink():
            h, _ = run.champion(rep)
            score = float(h["best"][-1])
            if which is None or score > best:
                best, which = score, rep
    if which is None:
        raise RunDirError(f"{os.fspath(run.path)!r} has no best genome in any replication")
    return int(which)


def load_genome(path: Union[str, os.PathLike[str]]) -> npt.NDArray[np.uint16]:
    """One genome from a ``.npy`` file: a (n_params,) array, or the last row of a 2-D one
    (as in ``best_genomes.npy``). uint16 genes; RunDirError if the file is unusable."""
    array = _genome_array(path)
    if array.ndim == 2:
        array = array[-1]
    return np.ascontiguousarray(array)


def _genome_array(path: Union[str, os.PathLike[str]]) -> npt.NDArray[np.uint16]:
    """The genes of a genome file, 1-D or 2-D, as :func:`load_genome` checks them."""
    check_path(path, "genome file")
    shown = os.fspath(path)
    try:
        # The header is checked before any data is read; a FIFO is refused, not waited on.
        array = load_npy(path, what="genome file", error=RunDirError)
    except FileNotFoundError:
        raise RunDirError(f"genome file {shown!r} does not exist") from None
    except OSError as exc:
        reason = exc.strerror or str(exc) or type(exc).__name__
        raise RunDirError(f"genome file {shown!r} cannot be read: {reason}") from None
    if array.ndim == 2 and array.shape[0] == 0:
        raise RunDirError(f"genome file {shown!r} holds no genome (shape {array.shape})")
    if array.ndim not in (1, 2) or array.dtype != np.uint16:
        raise RunDirError(
            f"genome file {shown!r} holds {with_article(array.dtype)} array of shape "
            f"{array.shape}; "
            "expected uint16 genes of shape (n_params,) or (generations, n_params)"
        )
    return array
