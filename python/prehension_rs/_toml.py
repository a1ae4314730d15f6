"""Reading TOML (stdlib ``tomllib`` or ``tomli``) and writing it (``tomli-w``).

The writer exists only to hand a merged partial config to Rust's ``resolve_config``; the
complete, canonical config text always comes back from Rust and is what gets saved, and a
resolved config is read as data from Rust (``resolve_config_dict``), not parsed here.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import Any

import tomli_w

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised only on Python < 3.11
    import tomli as tomllib

__all__ = ["TOMLDecodeError", "dumps", "loads"]

TOMLDecodeError = tomllib.TOMLDecodeError


def loads(text: str) -> dict[str, Any]:
    """Parse TOML text into nested dicts."""
    doc: dict[str, Any] = tomllib.loads(text)
    return doc


def dumps(doc: Mapping[str, Any]) -> str:
    """Write nested dicts as TOML such that ``loads(dumps(d)) == d``: tables, arrays (also
    of tables), str, int, float, bool. TypeError naming the key of any other value (a date
    or time included: no config key takes one)."""
    return tomli_w.dumps(_plain(doc, ()))


def _plain(value: Any, path: tuple[str, ...]) -> Any:
    """``value`` as dicts, lists and TOML scalars, checked."""
    if isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, Mapping):
        return {str(k): _plain(v, (*path, str(k))) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item, path) for item in value]
    where = ".".join(path)
    raise TypeError(f"{where}: cannot write a {type(value).__name__} as TOML: {value}")
