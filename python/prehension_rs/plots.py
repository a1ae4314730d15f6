"""Figures of a run: the import path of :mod:`prehension_rs.viz`, where they now live by
concern (figures, geometry, animation)."""

from __future__ import annotations

# The public names and their list live in one place, prehension_rs.viz.
from prehension_rs.viz import *  # noqa: F403
from prehension_rs.viz import __all__ as __all__
