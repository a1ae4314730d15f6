"""A run that starts from another run's population (``evolve --from RUN_DIR``).

Generation 0 of such a run is not random: it is the last population of one replication of
the source run, evaluated again under the new run's config (e.g. another finger speed).
The new run keeps its own copy, so it does not depend on the source directory afterwards::

    origin.json              where the population came from (ORIGIN_FILE)
    initial_population.npy   generation 0 of every replication (uint16, population x genes)

Both are written before ``config.toml`` on a fresh start, so a run directory whose config
exists has its origin too. The population's SHA-256 is part of the run's identity in its
checkpoints (:func:`identity_digest`): a checkpoint of another origin is refused.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
import numpy.typing as npt

from prehension_rs._files import atomic_write, atomic_write_text
from prehension_rs._inputs import load_npy, load_npz, open_regular, read_text
from prehension_rs.config import config_digest, run_digest
from prehension_rs.errors import RunDirError, with_article
from prehension_rs.run_dir.layout import (
    CHECKPOINT_FILE,
    CONFIG_FILE,
    FINAL_POPULATION_FILE,
    HISTORY_FILE,
    ORIGIN_FILE,
    POPULATION_FILE,
    rep_dir_name,
)

__all__ = [
    "Origin",
    "checkpoint_digests",
    "identity_digest",
    "names_the_run",
    "read_origin",
    "read_source",
    "recorded_population_sha256",
    "remove_origin",
    "write_origin",
]

_FORMAT = 1
#: Larger origin files are not ours.
_MAX_ORIGIN_BYTES = 1 << 16


@dataclass(frozen=True)
class Origin:
    """Generation 0 of a run and where it came from."""

    population: npt.NDArray[np.uint16]
    #: The source run directory, as given.
    source: str
    replication: int
    #: The generation of the source replication that this population is.
    source_generation: int
    #: :func:`~prehension_rs.config.config_digest` of the source run's config.toml.
    source_config_sha256: str

    @property
    def population_sha256(self) -> str:
        return _population_digest(self.population)

    def record(self) -> dict[str, Any]:
        """What ``origin.json`` holds (also ``summary.json``'s ``from``)."""
        return {
            "format": _FORMAT,
            "from": self.source,
            "replication": self.replication,
            "source_generation": self.source_generation,
            "source_config_sha256": self.source_config_sha256,
            "population_file": POPULATION_FILE,
            "population_sha256": self.population_sha256,
        }


def _population_digest(population: npt.NDArray[np.uint16]) -> str:
    data = np.ascontiguousarray(population, dtype="<u2")
    head = f"{data.shape[0]}x{data.shape[1]}:".encode()
    return hashlib.sha256(head + data.tobytes()).hexdigest()


def identity_digest(config_sha256: str, origin: Union[Origin, str, None]) -> str:
    """The digest a run stamps on its checkpoints: the config's, and for a run started from
    another run's population (an Origin, or its population's SHA-256) also that
    population's (a plain run's digest is unchanged)."""
    if origin is None:
        return config_sha256
    population = origin if isinstance(origin, str) else origin.population_sha256
    both = f"{config_sha256}+population:{population}"
    return hashlib.sha256(both.encode("ascii")).hexdigest()


def checkpoint_digests(config_toml: str, origin: Union[Origin, str, None]) -> tuple[str, ...]:
    """The digests that name the run of config text ``config_toml`` and ``origin`` in its
    checkpoints: the one this version stamps (:func:`identity_digest` of
    :func:`~prehension_rs.config.run_digest`) first, then those older versions stamped:
    the digest with ``SCHEDULE_KEYS`` in it, and the whole config's."""
    digests = (
        run_digest(config_toml),
        run_digest(config_toml, with_schedule=True),
        config_digest(config_toml),
    )
    return tuple(identity_digest(digest, origin) for digest in digests)


def names_the_run(stamp: str, digests: tuple[str, ...], *, records_order: bool) -> bool:
    """Whether a checkpoint's ``stamp`` names the run of :func:`checkpoint_digests`
    ``digests``: any of them for a checkpoint that records its trial order; one of an older
    version's for one that does not (it was written by a version before ``SCHEDULE_KEYS``,
    whose stamps kept the order the config saved beside it gave it)."""
    return stamp in (digests if records_order else digests[1:])


def recorded_population_sha256(out: Path) -> Optional[str]:
    """The population SHA-256 that ``out/origin.json`` records; None for a run that started
    from a random population. RunDirError, naming the file, if the record is damaged."""
    record = _origin_record(out)
    return None if record is None else str(record["population_sha256"])


def read_source(
    run_dir: Union[str, os.PathLike[str]], replication: int, *, population: int, n_params: int
) -> Origin:
    """The last population of replication ``replication`` of the run in ``run_dir``, to be
    generation 0 of a new run of ``population`` genomes of ``n_params`` genes.

    A finished replication gives its ``final_population.npy``; one still running, the
    population of its checkpoint. RunDirError (one line naming the file) if there is none,
    or if it does not fit the new run.
    """
    text = os.fspath(run_dir)
    if not text.strip():
        raise RunDirError("--from must name a run directory, got an empty string")
    root = Path(text)
    if not (root / CONFIG_FILE).is_file():
        raise RunDirError(f"--from {text!r} is not a run directory: it has no config.toml")
    if isinstance(replication, bool) or not isinstance(replication, int) or replication < 0:
        raise RunDirError(f"--from-replication must be an integer >= 0, got {replication!r}")
    rep_dir = root / rep_dir_name(replication)
    final, checkpoint = rep_dir / FINAL_POPULATION_FILE, rep_dir / CHECKPOINT_FILE
    shape = (population, n_params)
    if _regular_file(final):
        genes = _read_npy_file(final, shape)
    elif _regular_file(checkpoint):
        genes = _read_npz_member(checkpoint, "population", shape)
    else:
        raise RunDirError(
            f"--from {text!r} has no population for replication {replication}: "
            f"neither {os.fspath(final)!r} nor {os.fspath(checkpoint)!r} exists"
        )
    generation = _source_generation(rep_dir)
    try:
        source_config = (root / CONFIG_FILE).read_text("utf-8")
        digest = config_digest(source_config)
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise RunDirError(f"cannot read {os.fspath(root / CONFIG_FILE)!r}: {exc}") from None
    return Origin(genes, text, replication, generation, digest)


def _regular_file(path: Path) -> bool:
    return path.is_file() and not path.is_symlink()


def _source_generation(rep_dir: Path) -> int:
    """The generation of a replication's last population: its history's rows, minus one."""
    path = rep_dir / HISTORY_FILE
    try:
        text = read_text(path, what="history", error=RunDirError)
        rows = sum(1 for line in text.splitlines() if line.strip()) - 1
    except (OSError, UnicodeDecodeError) as exc:
        raise RunDirError(f"cannot read {os.fspath(path)!r}: {exc}") from None
    if rows < 1:
        raise RunDirError(f"{os.fspath(path)!r} has no generation")
    return rows - 1


def _genes(array: npt.NDArray[Any], where: str, shape: tuple[int, int]) -> npt.NDArray[np.uint16]:
    """``array`` if it is uint16 genes of ``shape``; RunDirError naming ``where`` otherwise."""
    if array.shape != shape or array.dtype != np.dtype("<u2"):
        raise RunDirError(
            f"{where} holds {with_article(array.dtype)} array of shape {array.shape}; this run "
            f"needs uint16 genes of shape {shape} (population x parameters)"
        )
    return np.ascontiguousarray(array, dtype=np.uint16)


def _read_npy_file(path: Path, shape: tuple[int, int]) -> npt.NDArray[np.uint16]:
    """The population of a ``.npy`` file (read as :func:`load_npy` bounds it)."""
    try:
        array = load_npy(path, what="population file", error=RunDirError)
    except OSError as exc:
        raise RunDirError(f"cannot read {os.fspath(path)!r}: {exc.strerror or exc}") from None
    return _genes(array, repr(os.fspath(path)), shape)


def _read_npz_member(path: Path, name: str, shape: tuple[int, int]) -> npt.NDArray[np.uint16]:
    """The array ``name`` of an ``.npz`` archive (read as :func:`load_npz` bounds it)."""
    try:
        _, arrays = load_npz(path, [name], what="checkpoint", error=RunDirError)
    except OSError as exc:
        raise RunDirError(f"cannot read {os.fspath(path)!r}: {exc.strerror or exc}") from None
    if name not in arrays:
        raise RunDirError(f"{os.fspath(path)!r} has no {name!r}")
    return _genes(arrays[name], f"{name!r} of {os.fspath(path)!r}", shape)


def write_origin(out: Path, origin: Origin) -> None:
    """Save ``origin`` in the run directory ``out`` (the population first)."""
    atomic_write(
        out / POPULATION_FILE,
        lambda handle: np.save(handle, origin.population, allow_pickle=False),
    )
    atomic_write_text(out / ORIGIN_FILE, json.dumps(origin.record(), indent=2) + "\n")


def remove_origin(out: Path) -> None:
    """Remove the origin files of a fresh start that does not start from a population."""
    for name in (ORIGIN_FILE, POPULATION_FILE):
        with contextlib.suppress(FileNotFoundError):
            (out / name).unlink()  # a symlink is removed, never its target


def read_origin(out: Path, *, population: int, n_params: int) -> Optional[Origin]:
    """The origin saved in the run directory ``out``, or None for a run that started from
    a random population. RunDirError if its files are unreadable or disagree."""
    record = _origin_record(out)
    if record is None:
        return None
    where = os.fspath(out / ORIGIN_FILE)
    population_path = out / POPULATION_FILE
    if not _regular_file(population_path):
        raise RunDirError(f"{os.fspath(population_path)!r} is missing or not a regular file")
    genes = _read_npy_file(population_path, (population, n_params))
    origin = Origin(
        genes,
        record["from"],
        record["replication"],
        record["source_generation"],
        record["source_config_sha256"],
    )
    if origin.population_sha256 != record["population_sha256"]:
        raise RunDirError(
            f"{os.fspath(population_path)!r} is not the population {where!r} records "
            "(its SHA-256 differs)"
        )
    return origin


def _origin_record(out: Path) -> Optional[dict[str, Any]]:
    """What ``out/origin.json`` holds, its fields checked; None if there is no origin.
    RunDirError if it is unreadable or not a record of this program."""
    record_path = out / ORIGIN_FILE
    if not record_path.exists() and not record_path.is_symlink():
        if (out / POPULATION_FILE).exists():
            raise RunDirError(f"{os.fspath(out)!r} has {POPULATION_FILE} but no {ORIGIN_FILE}")
        return None
    where = os.fspath(record_path)
    if not _regular_file(record_path):
        raise RunDirError(f"{where!r} is not a regular file")
    try:
        with open_regular(
            record_path, what="origin record", error=RunDirError, limit=_MAX_ORIGIN_BYTES
        ) as handle:
            raw = handle.read(_MAX_ORIGIN_BYTES + 1)
        if len(raw) > _MAX_ORIGIN_BYTES:
            raise RunDirError(f"{where!r} is larger than {_MAX_ORIGIN_BYTES} bytes")
        record = json.loads(raw.decode("utf-8"))
    except RunDirError:
        raise
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise RunDirError(f"cannot read {where!r}: {exc}") from None
    fields = {
        "format": int,
        "from": str,
        "replication": int,
        "source_generation": int,
        "source_config_sha256": str,
        "population_sha256": str,
    }
    if not isinstance(record, dict) or any(
        not isinstance(record.get(k), t) or isinstance(record.get(k), bool)
        for k, t in fields.items()
    ):
        raise RunDirError(f"{where!r} is not an origin record of this program")
    if record["format"] != _FORMAT:
        raise RunDirError(f"{where!r} has format {record['format']}, not {_FORMAT}")
    return record
