"""Reading TOML (stdlib ``tomllib`` or ``tomli``) and writing it (``tomli-w``).

Configs are parsed by Rust (:class:`prehension_rs.Config`). What is left here is the
digests of a saved ``config.toml`` (of its values as saved, so that an older run keeps its
identity) and the budget a resume writes into it.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import Any

import numpy as np
import tomli_w

from prehension_rs.errors import a_kind

if sys.version_info >= (3, 11):
    import tomllib
    from tomllib import TOMLDecodeError
else:  # pragma: no cover - exercised only on Python < 3.11
    import tomli as tomllib
    from tomli import TOMLDecodeError

__all__ = ["MAX_DEPTH", "TOMLDecodeError", "TOMLDepthError", "check_depth", "dumps", "loads"]

#: The deepest nesting of tables and arrays read or merged. A config is at most 4 deep (a
#: section, a key, an array of arrays); Rust's parser refuses 200 levels, while Python's
#: recursion limit would end a few hundred levels down in a ``RecursionError``.
MAX_DEPTH = 32


class TOMLDepthError(TOMLDecodeError):
    """TOML (or a mapping) nested deeper than :data:`MAX_DEPTH`."""


def loads(text: str) -> dict[str, Any]:
    """Parse TOML text into nested dicts; TOMLDepthError if nested deeper than
    :data:`MAX_DEPTH` levels (a dotted table header counts a level per dot)."""
    try:
        doc: dict[str, Any] = tomllib.loads(text)
    except RecursionError:
        raise TOMLDepthError(f"nested deeper than {MAX_DEPTH} levels") from None
    check_depth(doc)
    return doc


def check_depth(doc: Any) -> None:
    """TOMLDepthError if ``doc`` (dicts and lists) nests deeper than :data:`MAX_DEPTH`;
    walked without recursion, so any depth is measured."""
    stack: list[tuple[Any, int]] = [(doc, 1)]
    while stack:
        value, depth = stack.pop()
        if isinstance(value, Mapping):
            children: Any = value.values()
        elif isinstance(value, (list, tuple)):
            children = value
        else:
            continue
        if depth > MAX_DEPTH:
            raise TOMLDepthError(f"nested deeper than {MAX_DEPTH} levels")
        stack.extend((child, depth + 1) for child in children)


def dumps(doc: Mapping[str, Any]) -> str:
    """Write nested dicts as TOML such that ``loads(dumps(d)) == d``: tables, arrays (also
    of tables), str, int, float, bool. TypeError naming the key of any other value (a date
    or time included: no config key takes one)."""
    return tomli_w.dumps(_plain(doc, ()))


def _plain(value: Any, path: tuple[str, ...]) -> Any:
    """``value`` as dicts, lists and TOML scalars, checked; numpy scalars and arrays are
    numbers and lists like Python's own."""
    if isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, (np.bool_, np.integer, np.floating)):
        return value.item()
    if isinstance(value, np.ndarray):
        return _plain(value.tolist(), path)
    if isinstance(value, Mapping):
        return {str(k): _plain(v, (*path, str(k))) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item, path) for item in value]
    where = ".".join(path)
    raise TypeError(f"{where}: cannot write {a_kind(value)} as TOML: {value}")
