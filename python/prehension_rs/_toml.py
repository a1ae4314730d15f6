"""Reading TOML (stdlib ``tomllib`` or ``tomli``) and a small writer for merged configs.

The writer exists only to hand a merged partial config to Rust's ``resolve_config``; the
complete, canonical config text always comes back from Rust and is what gets saved.
"""

from __future__ import annotations

import json
import math
import re
import sys
from collections.abc import Mapping
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised only on Python < 3.11
    import tomli as tomllib

__all__ = ["TOMLDecodeError", "dumps", "loads"]

TOMLDecodeError = tomllib.TOMLDecodeError

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def loads(text: str) -> dict[str, Any]:
    """Parse TOML text into nested dicts."""
    doc: dict[str, Any] = tomllib.loads(text)
    return doc


def dumps(doc: Mapping[str, Any]) -> str:
    """Write nested dicts as TOML such that ``loads(dumps(d)) == d``.

    Supports tables, arrays of tables, inline arrays and tables, str, int, float, bool.
    """
    lines: list[str] = []
    _emit(lines, (), doc, array_item=False)
    return "\n".join(lines) + "\n"


def _is_table_array(value: Any) -> bool:
    return (
        isinstance(value, list)
        and len(value) > 0
        and all(isinstance(item, Mapping) for item in value)
    )


def _emit(
    lines: list[str], path: tuple[str, ...], table: Mapping[str, Any], *, array_item: bool
) -> None:
    plain = {
        k: v for k, v in table.items() if not isinstance(v, Mapping) and not _is_table_array(v)
    }
    tables = {k: v for k, v in table.items() if isinstance(v, Mapping)}
    arrays = {k: v for k, v in table.items() if _is_table_array(v)}
    header = ".".join(_key(part) for part in path)
    if array_item:
        lines.append(f"[[{header}]]")
    elif path and (plain or not (tables or arrays)):
        lines.append(f"[{header}]")
    for key, value in plain.items():
        lines.append(f"{_key(key)} = {_value(value, (*path, key))}")
    for key, value in tables.items():
        _emit(lines, (*path, key), value, array_item=False)
    for key, items in arrays.items():
        for item in items:
            _emit(lines, (*path, key), item, array_item=True)


def _key(key: str) -> str:
    return key if _BARE_KEY.match(key) else _string(key)


def _string(text: str) -> str:
    # JSON escapes are valid TOML basic-string escapes; TOML also forbids a raw DEL.
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def _value(value: Any, path: tuple[str, ...]) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, Mapping):
        inner = ", ".join(f"{_key(k)} = {_value(v, (*path, k))}" for k, v in value.items())
        return "{ " + inner + " }" if inner else "{}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(item, path) for item in value) + "]"
    where = ".".join(str(part) for part in path)
    raise TypeError(f"{where}: cannot write a {type(value).__name__} as TOML: {value}")
