"""The ``prehension-rs`` command (also ``python -m prehension_rs``): one table of commands
(:data:`._registry.COMMANDS`), each a name, its help, a function that adds its arguments
and one that runs it, grouped by concern: :mod:`.tools` (``info``, ``config``, ``figure``,
``bench``, ``script``), :mod:`.running` (``evolve``, ``study``, ``demo``), :mod:`.viewing`
(``plot``, ``table``, ``replay``, ``behaviour``, ``report``) and :mod:`.generalisation`
(``test positions``, ``test objects``); the options several commands share are defined once
in :mod:`._options`.

Every error a user can cause (bad option, bad config, unusable output directory) ends with
one line ``prehension-rs: error: ...`` on stderr and exit code 2.
"""

from __future__ import annotations

from prehension_rs.cli._main import main
from prehension_rs.cli._registry import build_parser

__all__ = ["build_parser", "main"]
