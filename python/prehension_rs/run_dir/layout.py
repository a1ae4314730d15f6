"""The names of a run directory's files and folders, and which of them are results."""

from __future__ import annotations

import contextlib
import os
import re
from pathlib import Path
from typing import Optional

import numpy as np

from prehension_rs.errors import RunDirError

__all__ = [
    "BEST_GENOMES_FILE",
    "CHECKPOINT_FILE",
    "CONFIG_FILE",
    "FIGS_DIR",
    "FINAL_FITNESS_FILE",
    "FINAL_POPULATION_FILE",
    "HISTORY_FILE",
    "LOCK_FILE",
    "ORIGIN_FILE",
    "POPULATION_FILE",
    "REP_DIR",
    "RESULT_FILES",
    "SUMMARY_FILE",
    "enclosing_run",
    "holds_results",
    "is_run_dir",
    "rep_dir_name",
    "rep_dirs",
    "replication_indices",
]

#: The resolved config: the run's identity.
CONFIG_FILE = "config.toml"
#: Locked (flock) by the process running the run, for its life.
LOCK_FILE = ".lock"
#: Written when the run stops (finished or interrupted).
SUMMARY_FILE = "summary.json"
#: Where a run started from another run's population came from.
ORIGIN_FILE = "origin.json"
#: Generation 0 of every replication of a run started from another run's population.
POPULATION_FILE = "initial_population.npy"
#: The figures of the analysis commands, by default.
FIGS_DIR = "figs"

#: One row per generation, in a replication's directory.
HISTORY_FILE = "history.csv"
#: (generations so far, n_params) uint16: each generation's best genome.
BEST_GENOMES_FILE = "best_genomes.npy"
#: The replication's state after its last finished generation.
CHECKPOINT_FILE = "checkpoint.npz"
#: The last generation's genomes (uint16), when the replication is complete.
FINAL_POPULATION_FILE = "final_population.npy"
#: And their fitness (float64).
FINAL_FITNESS_FILE = "final_fitness.npy"

#: A replication's directory: ``rep_XX``.
REP_DIR = re.compile(r"^rep_(\d+)$")

#: Files of a replication directory that are results: a directory without any of them (a
#: replication killed in its first generation) holds nothing to keep.
RESULT_FILES = (
    CHECKPOINT_FILE,
    HISTORY_FILE,
    BEST_GENOMES_FILE,
    FINAL_POPULATION_FILE,
    FINAL_FITNESS_FILE,
)


def rep_dir_name(replication: int) -> str:
    """The directory name of replication ``replication``: ``rep_00``, ``rep_01``...;
    RunDirError unless it is an integer >= 0."""
    if isinstance(replication, bool) or not isinstance(replication, (int, np.integer)):
        raise RunDirError(f"a replication is an integer >= 0, got {replication!r}")
    if replication < 0:
        raise RunDirError(f"a replication is an integer >= 0, got {replication}")
    return f"rep_{int(replication):02d}"


def rep_dirs(out: Path) -> list[Path]:
    """Every ``rep_*`` entry of ``out``, sorted (whatever it is: the guards look at it)."""
    return sorted(out.glob("rep_*"))


def replication_indices(out: Path) -> tuple[int, ...]:
    """The indices of the replication directories (``rep_XX``) in ``out``, ascending."""
    return tuple(
        sorted(
            int(m.group(1))
            for entry in out.iterdir()
            if entry.is_dir() and (m := REP_DIR.match(entry.name))
        )
    )


def holds_results(out: Path) -> list[str]:
    """The results in ``out``: ``summary.json`` and the result files of its ``rep_*``
    directories (``config.toml`` alone is not one: it names a run that has none yet)."""
    if not out.is_dir():
        return []
    found = []
    for entry in sorted(out.iterdir(), key=lambda e: e.name):
        if entry.name == SUMMARY_FILE:
            found.append(entry.name)
        elif entry.name.startswith("rep_") and entry.is_dir():
            found += [f"{entry.name}/{n}" for n in RESULT_FILES if (entry / n).exists()]
        elif entry.name.startswith("rep_"):
            found.append(entry.name)
    return found


def is_run_dir(path: Path) -> bool:
    """Whether ``path`` is a run directory of ``evolve``: a ``config.toml`` beside the run's
    lock or a replication directory."""
    if not (path / CONFIG_FILE).is_file():
        return False
    return (path / LOCK_FILE).exists() or any(REP_DIR.match(entry.name) for entry in path.iterdir())


def enclosing_run(path: Path) -> Optional[Path]:
    """The run directory of ``evolve`` that ``path`` lies inside (one of its parents), or
    None: a run or a study written there would mix its files with that run's."""
    for parent in Path(os.path.abspath(path)).parents:
        with contextlib.suppress(OSError):
            if is_run_dir(parent):
                return parent
    return None
