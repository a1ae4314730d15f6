"""Evolution of prehension in an anthropomorphic neurorobotic arm (Massera et al., 2007).

The physics, the network and the evaluation of genomes run in Rust (``prehension_rs._native``);
this package holds the genetic algorithm, the run loop with its logs and checkpoints, and the
command line. See ``prehension-rs --help``.
"""

from __future__ import annotations

import os

# All heavy work runs in the Rust core; numpy's OpenBLAS worker threads would only spin beside
# the evaluator's threads (measured: 3.8% of a 1-thread bench's CPU samples). A user's own
# setting wins, and nothing changes if numpy was imported first.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from prehension_rs._native import (
    ConfigError,
    Evaluator,
    GenomeError,
    PrehensionError,
    __version__,
    default_config_toml,
    hill_muscle_force,
    model_info,
    resolve_config,
)
from prehension_rs.config import load_config
from prehension_rs.errors import CheckpointError, GltfError, RunDirError
from prehension_rs.evolve import evolve
from prehension_rs.ga import TruncationGA

__all__ = [
    "CheckpointError",
    "ConfigError",
    "Evaluator",
    "GenomeError",
    "GltfError",
    "PrehensionError",
    "RunDirError",
    "TruncationGA",
    "__version__",
    "default_config_toml",
    "evolve",
    "hill_muscle_force",
    "load_config",
    "model_info",
    "resolve_config",
]
