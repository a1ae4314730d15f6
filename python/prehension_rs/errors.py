"""Errors raised by the Python layer, all under the native ``PrehensionError`` base, and
how their messages name a refused value's type."""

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


def with_article(name: object) -> str:
    """``name`` (a type's or a dtype's) after its article, as a message says it: ``an
    int``, ``a float``, ``an int64``, ``a uint16``, ``an ndarray`` ("an" before a, e, i or
    o, and before ndarray, said "en-dee-array")."""
    text = str(name)
    vowel = text[:1].lower() in ("a", "e", "i", "o") or text == "ndarray"
    return f"{'an' if vowel else 'a'} {text}"


def a_kind(value: object) -> str:
    """The type of ``value`` with its article (:func:`with_article`), ``None`` for None:
    what a message says a refused argument was."""
    return "None" if value is None else with_article(type(value).__name__)


def value_and_kind(value: object) -> str:
    """A refused value as a message shows it: its repr and its type, ``2.0 (a float)``;
    ``None`` alone."""
    return "None" if value is None else f"{value!r} ({a_kind(value)})"
