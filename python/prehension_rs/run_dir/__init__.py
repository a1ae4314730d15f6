"""A run directory: its layout, its lock and guards, and opening it to read (the analysis
commands, study, report) or to write and resume (``evolve``, ``study``).

Layout (the names are in :mod:`prehension_rs.run_dir.layout`)::

    config.toml            the resolved config (the run's identity)
    .lock                  locked (flock) by the process running the run, for its life
    summary.json           written when the run stops (finished or interrupted)
    origin.json            with --from: where generation 0 came from (run_dir.origin)
    initial_population.npy with --from: generation 0 of every replication
    rep_00/history.csv     one row per generation (HISTORY_COLUMNS)
    rep_00/best_genomes.npy      (generations so far, n_params) uint16
    rep_00/checkpoint.npz        state after the last finished generation
    rep_00/final_population.npy  last generation's genomes (uint16), when complete
    rep_00/final_fitness.npy     and their fitness (float64)
    figs/                  the figures of the analysis commands, by default

The checkpoint is the source of truth: it is written first (atomically) after each
generation, and on resume ``history.csv`` and ``best_genomes.npy`` are rewritten from it,
so a run killed at any moment resumes to the history an uninterrupted run would have had
(apart from ``wall_s``, which is measured). A replication without a checkpoint has no
results yet: a resume starts it from generation 0 (also replication 0 of a run killed
before its first checkpoint), and a fresh start may reuse a directory that holds nothing
else (its ``config.toml`` is replaced).

One process at a time: ``evolve`` holds an exclusive ``fcntl.flock`` on ``.lock`` in the
run directory from before it reads or writes anything there until it returns; a second
process on the same directory is refused (RunDirError). The kernel releases the lock when
its process dies, so a run killed by SIGKILL resumes at once. Temporary files of
interrupted writes (``.NAME.tmpPID-HEX``) are removed when a run starts or resumes. A run
writes only inside directories of its own: a ``rep_XX``, lock or (for the analysis
commands' default output) ``figs`` that is a symlink is refused, never followed.
"""

from __future__ import annotations

from prehension_rs.run_dir.checkpoint import CHECKPOINT_FORMAT, RepState
from prehension_rs.run_dir.history import (
    BEST_TRIAL_COLUMNS,
    COLUMN,
    HISTORY_COLUMNS,
    INT_COLUMNS,
    read_history,
    trial_metrics,
)
from prehension_rs.run_dir.layout import (
    BEST_GENOMES_FILE,
    CHECKPOINT_FILE,
    CONFIG_FILE,
    FIGS_DIR,
    FINAL_FITNESS_FILE,
    FINAL_POPULATION_FILE,
    HISTORY_FILE,
    LOCK_FILE,
    ORIGIN_FILE,
    POPULATION_FILE,
    SUMMARY_FILE,
    rep_dir_name,
)
from prehension_rs.run_dir.lock import DirectoryLock, not_a_symlink, own_subdir
from prehension_rs.run_dir.origin import Origin
from prehension_rs.run_dir.reading import RunData, best_replication, load_genome, open_run
from prehension_rs.run_dir.summary import describe_result
from prehension_rs.run_dir.writing import (
    Replication,
    RunWriter,
    np_save,
    out_dir_path,
    saved_config,
)

__all__ = [
    "BEST_GENOMES_FILE",
    "BEST_TRIAL_COLUMNS",
    "CHECKPOINT_FILE",
    "CHECKPOINT_FORMAT",
    "COLUMN",
    "CONFIG_FILE",
    "FIGS_DIR",
    "FINAL_FITNESS_FILE",
    "FINAL_POPULATION_FILE",
    "HISTORY_COLUMNS",
    "HISTORY_FILE",
    "INT_COLUMNS",
    "LOCK_FILE",
    "ORIGIN_FILE",
    "POPULATION_FILE",
    "SUMMARY_FILE",
    "DirectoryLock",
    "Origin",
    "RepState",
    "Replication",
    "RunData",
    "RunWriter",
    "best_replication",
    "describe_result",
    "load_genome",
    "not_a_symlink",
    "np_save",
    "open_run",
    "out_dir_path",
    "own_subdir",
    "read_history",
    "rep_dir_name",
    "saved_config",
    "trial_metrics",
]
