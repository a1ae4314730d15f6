"""Evolution of prehension in an anthropomorphic neurorobotic arm (Massera et al., 2007).

The physics, the network and the evaluation of genomes run in Rust (``prehension_rs._native``);
this package holds the genetic algorithm, the run loop with its logs and checkpoints, and the
command line. See ``prehension-rs --help``.
"""

from __future__ import annotations

# First: limits numpy's OpenBLAS threads before anything imports numpy.
from prehension_rs import _threads as _threads
from prehension_rs._native import (
    Config,
    ConfigError,
    Evaluator,
    GenomeError,
    PrehensionError,
    __version__,
    hill_muscle_force,
    model_info,
)
from prehension_rs.config import load_config
from prehension_rs.errors import (
    CheckpointError,
    GAError,
    GltfError,
    RunDirError,
    TrialDivergedError,
)
from prehension_rs.evolve import evolve
from prehension_rs.ga import TruncationGA

__all__ = [
    "CheckpointError",
    "Config",
    "ConfigError",
    "Evaluator",
    "GAError",
    "GenomeError",
    "GltfError",
    "PrehensionError",
    "RunDirError",
    "TrialDivergedError",
    "TruncationGA",
    "__version__",
    "evolve",
    "hill_muscle_force",
    "load_config",
    "model_info",
]
