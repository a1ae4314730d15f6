"""Errors raised by the Python layer, all under the native ``PrehensionError`` base."""

from __future__ import annotations

from prehension_rs._native import PrehensionError


class RunDirError(PrehensionError):
    """An output directory cannot be used: it holds other results, or nothing to resume."""


class CheckpointError(PrehensionError):
    """A checkpoint is missing, truncated, corrupted or belongs to another run."""


class GltfError(PrehensionError):
    """A trial record cannot be exported as glTF, or a file is not a glTF 2.0 binary."""


class TrialDivergedError(PrehensionError):
    """A recorded trial diverged too early (its physics blew up) to draw or export."""


class GAError(PrehensionError, ValueError):
    """A genetic algorithm's settings, fitness values or state are unusable (also a
    ``ValueError``, which it was before it had a class of its own)."""
