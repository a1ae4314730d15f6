"""Experiment configs: a preset, then a user file, then ``section.key=value`` overrides.

The config is one native object, :class:`Config`: Rust merges the layers, rejects unknown
keys and out-of-range values, fills every default and keeps the result, parsed once. That
object is what :class:`~prehension_rs.Evaluator`, ``model_info`` and the scripts take; its
:meth:`Config.to_toml` is what a run saves beside its results. Python only reads the files
(Rust does no I/O), so no default or validation rule is restated here.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from importlib import resources
from typing import Any, Optional, Union

import numpy as np

from prehension_rs import _toml
from prehension_rs._inputs import read_text
from prehension_rs._native import Config, ConfigError
from prehension_rs._native import merge_layers as _merge_layers
from prehension_rs.errors import a_kind, value_and_kind

__all__ = [
    "BUDGET_KEYS",
    "PRESETS",
    "SCHEDULE_KEYS",
    "TRIAL_ORDERS",
    "Config",
    "ConfigSource",
    "EvolutionSettings",
    "as_config",
    "config_digest",
    "config_layer",
    "load_config",
    "merge",
    "merge_layers",
    "preset_text",
    "resolved_dict",
    "run_digest",
    "trial_scene_object",
]

#: Names accepted by ``--preset``; each is ``configs/<name>.toml`` in this package.
PRESETS: tuple[str, ...] = ("paper", "quick")

#: A config given as a :class:`Config`, as TOML text (a ``str``), as nested dicts, or as the
#: path of a TOML file (a ``pathlib.Path`` or other ``os.PathLike``: a ``str`` is always TOML
#: text, and one that is not valid TOML but looks like a file name gets a ConfigError saying
#: to pass a Path).
ConfigSource = Union[Config, str, Mapping[str, Any], "os.PathLike[str]"]


def preset_text(name: str) -> str:
    """The TOML text of a preset; ConfigError naming the allowed values if unknown."""
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; allowed: {', '.join(PRESETS)}")
    return (
        resources.files("prehension_rs")
        .joinpath("configs")
        .joinpath(f"{name}.toml")
        .read_text("utf-8")
    )


def _read_file(path: str | os.PathLike[str]) -> str:
    shown = os.fspath(path)
    try:
        return read_text(path, what="config file", error=ConfigError)
    except OSError as exc:
        raise ConfigError(f"cannot read config file {shown!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"config file {shown!r} is not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at "
            f"offset {exc.start}); TOML files are UTF-8"
        ) from None


def _plain(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python's own numbers and lists (Rust takes
    dicts, lists, str, int, float and bool, and names the key of anything else)."""
    if isinstance(value, (np.bool_, np.integer, np.floating)):
        return value.item()
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    return value


def config_layer(source: ConfigSource, origin: str = "config") -> tuple[str, Any]:
    """One layer of :meth:`Config.from_layers`: its name in errors and its TOML text or data
    (a file read, numpy values made Python's)."""
    if isinstance(source, Config):
        return origin, source.to_toml()
    if isinstance(source, str):
        return origin, source
    if isinstance(source, Mapping):
        try:
            _toml.check_depth(source)
        except _toml.TOMLDepthError as exc:
            raise ConfigError(f"{origin}: the mapping is {exc}") from None
        return origin, _plain(source)
    if isinstance(source, os.PathLike):
        return os.fspath(source), _read_file(source)
    raise ConfigError(
        "config must be TOML text (a str), a path (os.PathLike), a mapping or a Config, "
        f"got {a_kind(source)}"
    )


def _layers(preset: Optional[str], config: ConfigSource | None) -> list[tuple[str, Any]]:
    """The layers of a preset (none: ``None``), then a user config."""
    layers = [] if preset is None else [(f"preset {preset!r}", preset_text(preset))]
    if config is not None:
        layers.append(config_layer(config))
    return layers


def _looks_like_a_file_name(text: str) -> bool:
    return "\n" not in text.strip() and (text.endswith(".toml") or os.path.exists(text))


def override_list(overrides: Iterable[str] | None) -> list[str]:
    """``overrides`` as a list of ``section.key=value`` strings (None: none); ConfigError
    for a single string (it would be taken a character at a time) or an item not a str."""
    if overrides is None:
        return []
    if isinstance(overrides, (str, bytes)):
        raise ConfigError(
            f"overrides must be a list of 'section.key=value' strings, got the string "
            f"{overrides!r}; wrap it in a list"
        )
    try:
        items = list(overrides)
    except TypeError:
        raise ConfigError(
            f"overrides must be a list of 'section.key=value' strings, got {a_kind(overrides)}"
        ) from None
    for item in items:
        if not isinstance(item, str):
            raise ConfigError(
                f"overrides must be 'section.key=value' strings, got {value_and_kind(item)}"
            )
    return items


def load_config(
    preset: Optional[str] = "paper",
    config: ConfigSource | None = None,
    overrides: Iterable[str] | None = (),
) -> Config:
    """The :class:`Config` of a preset (none: ``None``), then a user config, then
    ``section.key=value`` strings, merged, validated and completed by Rust.

    ``config`` is a :data:`ConfigSource`: a ``str`` is TOML text, a file is read from a
    ``pathlib.Path`` (``load_config("paper", "my.toml")`` is a ConfigError that says so).
    """
    try:
        return Config.from_layers(_layers(preset, config), override_list(overrides))
    except ConfigError as exc:
        if (
            isinstance(config, str)
            and str(exc).startswith("config: invalid TOML")
            and _looks_like_a_file_name(config)
        ):
            raise ConfigError(
                f"config {config!r} is read as TOML text, and is not valid TOML "
                f"({str(exc).removeprefix('config: invalid TOML: ')}); to read the file, "
                f"pass a path: pathlib.Path({config!r})"
            ) from None
        raise


def as_config(source: ConfigSource | None) -> Config:
    """A config argument as a :class:`Config` (``None``: the paper's defaults): what the
    native API calls for a path or a mapping."""
    if isinstance(source, Config):
        return source
    return load_config(None, source)


def merge_layers(
    preset: Optional[str] = "paper",
    config: ConfigSource | None = None,
    overrides: Iterable[str] | None = (),
) -> dict[str, Any]:
    """The partial config of a preset (none: ``None``), then a user config, then
    ``section.key=value`` strings, merged by Rust but not resolved: only what they say (what
    a resume applies over a run's saved config)."""
    doc: dict[str, Any] = _merge_layers(_layers(preset, config), override_list(overrides))
    return doc


def resolved_dict(source: ConfigSource | None = None) -> dict[str, Any]:
    """A config source (``None``: the paper's defaults), validated and completed by Rust, as
    nested dicts with every key present."""
    result: dict[str, Any] = as_config(source).to_dict()
    return result


def config_digest(config_toml: str) -> str:
    """SHA-256 of a config's values (the digest ``evolve`` puts in checkpoints): of the
    values, not the text, so that a reformatted but equal config still resumes. Of the text
    as given (a saved config of an older version keeps its digest): not resolved here."""
    canonical = json.dumps(_parsed(config_toml), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def _parsed(config_toml: object) -> dict[str, Any]:
    """Config text parsed for a digest; ConfigError if it is not TOML text."""
    if not isinstance(config_toml, str):
        raise ConfigError(f"config_toml must be TOML text (a str), got {a_kind(config_toml)}")
    try:
        return _toml.loads(config_toml)
    except _toml.TOMLDecodeError as exc:
        raise ConfigError(f"config_toml is not valid TOML: {exc}") from None


#: The ``[evolution]`` keys that set a run's budget, not what it computes: a resume may raise
#: them (more generations, more replications) and they are not part of :func:`run_digest`.
BUDGET_KEYS: tuple[str, ...] = ("generations", "replications")

#: The ``[evolution]`` keys that schedule a run's work, not what it selects: a resume may
#: change them, for the replications that start after it (one that has started keeps the
#: value it started with, recorded in its checkpoint), and they are not part of
#: :func:`run_digest`.
SCHEDULE_KEYS: tuple[str, ...] = ("trial_order",)


#: The values of ``evolution.trial_order`` (Rust validates a config's; this list is for a
#: replication's own, read from its checkpoint).
TRIAL_ORDERS: tuple[str, ...] = ("trial", "parent_weakest_first")


def run_digest(config_toml: str, *, with_schedule: bool = False) -> str:
    """SHA-256 of a run's identity (the digest ``evolve`` puts in checkpoints): of the
    config's values without its budget (``BUDGET_KEYS``) and its schedule
    (``SCHEDULE_KEYS``), so that a run extended to more generations or replications keeps
    its checkpoints, byte for byte those of a run started with the larger budget, and a
    run may change its schedule. ``with_schedule``: the digest of the versions before
    ``SCHEDULE_KEYS``, which kept them in it."""
    left_out = BUDGET_KEYS if with_schedule else (*BUDGET_KEYS, *SCHEDULE_KEYS)
    doc = _parsed(config_toml)
    evolution = doc.get("evolution")
    if isinstance(evolution, dict):
        doc["evolution"] = {k: v for k, v in evolution.items() if k not in left_out}
    canonical = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def merge(base: Mapping[str, Any], overlay: Mapping[str, Any]) -> dict[str, Any]:
    """Deep merge: tables merge key by key, any other value in ``overlay`` replaces.
    ConfigError unless both are mappings."""
    for name, value in (("base", base), ("overlay", overlay)):
        if not isinstance(value, Mapping):
            raise ConfigError(f"merge: {name} must be a mapping, got {a_kind(value)}")
    out: dict[str, Any] = {
        k: (merge({}, v) if isinstance(v, Mapping) else v) for k, v in base.items()
    }
    for key, value in overlay.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge(out[key], value)
        elif isinstance(value, Mapping):
            out[key] = merge({}, value)
        else:
            out[key] = value
    return out


@dataclass(frozen=True)
class EvolutionSettings:
    """The ``[evolution]`` section of a resolved config (SPEC.md section 6)."""

    population: int
    parents: int
    copies_per_parent: int
    mutation_rate: float
    generations: int
    replications: int
    seed: int
    early_stop: bool = False
    #: The order of a new genome's trials under ``early_stop`` (``config --doc`` lists the
    #: values).
    trial_order: str = "trial"

    @classmethod
    def from_config(cls, config: ConfigSource) -> EvolutionSettings:
        """The section of a config, as Rust validated it (a runnable truncation GA: the
        population is parents x copies, every count >= 1)."""
        section = as_config(config).get("evolution")
        return cls(**{name: section[name] for name in cls.__dataclass_fields__})


def trial_scene_object(scene: Mapping[str, Any], trial: object) -> dict[str, Any]:
    """Trial ``trial``'s object in ``model_info``'s ``scene`` (its ``trial_objects``);
    ConfigError unless ``trial`` is an integer index of those trials (a negative one is no
    trial, not one counted from the end)."""
    objects = scene["trial_objects"]
    if (
        isinstance(trial, bool)
        or not isinstance(trial, (int, np.integer))
        or not 0 <= int(trial) < len(objects)
    ):
        raise ConfigError(
            f"trial must be an integer in [0, {len(objects) - 1}] (the config's "
            f"{len(objects)} trials), got {trial!r}"
        )
    return dict(objects[int(trial)])
