"""Experiment configs: a preset, then a user file, then ``section.key=value`` overrides.

Rust owns the schema: :func:`load_config` merges the layers into one partial TOML document
and hands it to ``resolve_config``, which rejects unknown keys and out-of-range values and
returns the complete config text. That text is what every run saves beside its results.
Python reads a config as data from Rust (:func:`resolved_dict`, every default filled), so
no default is restated here.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from importlib import resources
from typing import Any, Optional, Union

from prehension_rs import _toml
from prehension_rs._inputs import read_text
from prehension_rs._native import ConfigError, resolve_config, resolve_config_dict

__all__ = [
    "ABSENT_MEANS",
    "BUDGET_KEYS",
    "PRESETS",
    "TRIAL_ORDERS",
    "ConfigSource",
    "EvolutionSettings",
    "apply_overrides",
    "complete_absent",
    "config_digest",
    "dump_partial",
    "load_config",
    "merge",
    "merge_layers",
    "parse_override",
    "preset_text",
    "resolved_dict",
    "run_digest",
    "source_text",
    "to_dict",
]

#: Names accepted by ``--preset``; each is ``configs/<name>.toml`` in this package.
PRESETS: tuple[str, ...] = ("paper", "quick")

#: A config given as TOML text (a ``str``), as nested dicts, or as the path of a TOML file
#: (a ``pathlib.Path`` or other ``os.PathLike``: a ``str`` is always TOML text, and one that
#: is not valid TOML but looks like a file name gets a ConfigError saying to pass a Path).
ConfigSource = Union[str, Mapping[str, Any], "os.PathLike[str]"]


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


def _parse(text: str, origin: str) -> dict[str, Any]:
    try:
        return _toml.loads(text)
    except _toml.TOMLDecodeError as exc:
        raise ConfigError(f"{origin}: invalid TOML: {exc}") from None


def _parse_str(text: str) -> dict[str, Any]:
    try:
        return _toml.loads(text)
    except _toml.TOMLDecodeError as exc:
        if "\n" not in text.strip() and (text.endswith(".toml") or os.path.exists(text)):
            raise ConfigError(
                f"config {text!r} is read as TOML text, and is not valid TOML ({exc}); "
                f"to read the file, pass a path: pathlib.Path({text!r})"
            ) from None
        raise ConfigError(f"config: invalid TOML: {exc}") from None


def _read_file(path: str | os.PathLike[str]) -> dict[str, Any]:
    shown = os.fspath(path)
    try:
        text = read_text(path, what="config file", error=ConfigError)
    except OSError as exc:
        raise ConfigError(f"cannot read config file {shown!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"config file {shown!r} is not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at "
            f"offset {exc.start}); TOML files are UTF-8"
        ) from None
    return _parse(text, shown)


def dump_partial(doc: Mapping[str, Any]) -> str:
    """A merged partial config as TOML text for ``resolve_config``; ConfigError naming the
    key of a value that TOML config keys never take (a date or time, any non-TOML object)."""
    try:
        return _toml.dumps(doc)
    except TypeError as exc:
        raise ConfigError(
            f"{exc}; config values are numbers, booleans, strings, arrays and tables "
            "(a date or time is no config key's value)"
        ) from None


def to_dict(source: ConfigSource) -> dict[str, Any]:
    """A config source as nested dicts (a deep copy for mappings)."""
    if isinstance(source, str):
        return _parse_str(source)
    if isinstance(source, Mapping):
        try:
            _toml.check_depth(source)
        except _toml.TOMLDepthError as exc:
            raise ConfigError(f"config: the mapping is {exc}") from None
        return merge({}, source)
    return _read_file(source)


def resolved_dict(source: ConfigSource | None = None) -> dict[str, Any]:
    """A config source (``None``: the paper's defaults), validated and completed by Rust, as
    nested dicts with every key present."""
    if source is None:
        return resolve_config_dict("")
    if isinstance(source, str):
        try:
            return resolve_config_dict(source)
        except ConfigError:
            _parse_str(source)  # not TOML: say so (and whether it looks like a file name)
            raise
    return resolve_config_dict(dump_partial(to_dict(source)))


def config_digest(config_toml: str) -> str:
    """SHA-256 of a config's values (the digest ``evolve`` puts in checkpoints): of the
    values, not the text, so that a reformatted but equal config still resumes. Of the text
    as given (a saved config of an older version keeps its digest): not resolved here."""
    canonical = json.dumps(_toml.loads(config_toml), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


#: The ``[evolution]`` keys that set a run's budget, not what it computes: a resume may raise
#: them (more generations, more replications) and they are not part of :func:`run_digest`.
BUDGET_KEYS: tuple[str, ...] = ("generations", "replications")


def run_digest(config_toml: str) -> str:
    """SHA-256 of a run's identity (the digest ``evolve`` puts in checkpoints): of the
    config's values without its budget (``BUDGET_KEYS``), so that a run extended to more
    generations or replications keeps its checkpoints, byte for byte those of a run started
    with the larger budget."""
    doc = _toml.loads(config_toml)
    evolution = doc.get("evolution")
    if isinstance(evolution, dict):
        doc["evolution"] = {k: v for k, v in evolution.items() if k not in BUDGET_KEYS}
    canonical = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def merge(base: Mapping[str, Any], overlay: Mapping[str, Any]) -> dict[str, Any]:
    """Deep merge: tables merge key by key, any other value in ``overlay`` replaces."""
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


def parse_override(item: str) -> tuple[list[str], Any]:
    """``"section.key=value"`` -> (["section", "key"], value).

    The value is read as a TOML literal (``3``, ``0.5``, ``true``, ``"x"``, ``[1, 2]``);
    anything that is not one is kept as a plain string.
    """
    key, sep, raw = item.partition("=")
    path = [part.strip() for part in key.strip().split(".")]
    if not sep or not all(path):
        raise ConfigError(f"--set expects section.key=value, got {item!r}")
    raw = raw.strip()
    try:
        value: Any = _toml.loads(f"v = {raw}")["v"]
    except _toml.TOMLDepthError as exc:
        raise ConfigError(f"--set {key.strip()}: the value is {exc}") from None
    except _toml.TOMLDecodeError:
        value = raw
    return path, value


def apply_overrides(doc: Mapping[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """Apply ``section.key=value`` strings to a copy of ``doc``."""
    out = merge({}, doc)
    for item in overrides:
        path, value = parse_override(item)
        table: dict[str, Any] = out
        for depth, part in enumerate(path[:-1]):
            child = table.setdefault(part, {})
            if not isinstance(child, dict):
                where = ".".join(path[: depth + 1])
                raise ConfigError(f"--set {item!r}: {where} is a value, not a section")
            table = child
        table[path[-1]] = value
    return out


def merge_layers(
    preset: Optional[str] = "paper",
    config: ConfigSource | None = None,
    overrides: Iterable[str] = (),
) -> dict[str, Any]:
    """The partial config of a preset (none: ``None``), then a user config, then
    ``section.key=value`` strings."""
    doc = {} if preset is None else _parse(preset_text(preset), f"preset {preset!r}")
    if config is not None:
        doc = merge(doc, to_dict(config))
    return apply_overrides(doc, overrides)


def load_config(
    preset: str = "paper",
    config: ConfigSource | None = None,
    overrides: Iterable[str] = (),
) -> str:
    """:func:`merge_layers`, validated and completed by Rust: the resolved TOML text.

    ``config`` is a :data:`ConfigSource`: a ``str`` is TOML text, a file is read from a
    ``pathlib.Path`` (``load_config("paper", "my.toml")`` is a ConfigError that says so).
    """
    return resolve_config(dump_partial(merge_layers(preset, config, overrides)))


#: The values of ``evolution.trial_order``: ``"trial"`` (trial index order, the default) or
#: ``"parent_weakest_first"`` (with ``early_stop``, a new genome runs first the trials its
#: parent scored lowest, ties by trial index, so that one that cannot be selected stops
#: sooner; selection and the files are the same). Without ``early_stop`` it has no effect.
TRIAL_ORDERS: tuple[str, ...] = ("trial", "parent_weakest_first")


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
    #: ``"trial"`` or ``"parent_weakest_first"``: the order of a new genome's trials under
    #: ``early_stop`` (no effect without it); see :data:`TRIAL_ORDERS`.
    trial_order: str = "trial"

    @classmethod
    def from_toml(cls, resolved: str) -> EvolutionSettings:
        """Read the section from config text (resolved by Rust); check that the GA can run
        it."""
        section = resolve_config_dict(resolved)["evolution"]
        settings = cls(
            population=int(section["population"]),
            parents=int(section["parents"]),
            copies_per_parent=int(section["copies_per_parent"]),
            mutation_rate=float(section["mutation_rate"]),
            generations=int(section["generations"]),
            replications=int(section["replications"]),
            seed=int(section["seed"]),
            early_stop=bool(section["early_stop"]),
            trial_order=str(section["trial_order"]),
        )
        settings.check()
        return settings

    def check(self) -> None:
        """ConfigError unless the numbers describe a runnable truncation GA."""
        for name in ("population", "parents", "copies_per_parent", "generations", "replications"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"evolution.{name} must be >= 1, got {getattr(self, name)}")
        if not 0.0 <= self.mutation_rate <= 1.0:
            raise ConfigError(
                f"evolution.mutation_rate must be in [0, 1], got {self.mutation_rate}"
            )
        if self.seed < 0:
            raise ConfigError(f"evolution.seed must be >= 0, got {self.seed}")
        if self.trial_order not in TRIAL_ORDERS:
            raise ConfigError(
                f"evolution.trial_order must be one of {', '.join(TRIAL_ORDERS)}, "
                f"got {self.trial_order!r}"
            )
        if self.parents * self.copies_per_parent != self.population:
            raise ConfigError(
                "evolution.population must equal parents x copies_per_parent "
                f"({self.parents} x {self.copies_per_parent} = "
                f"{self.parents * self.copies_per_parent}), got {self.population}"
            )


#: Keys added to the schema after runs were saved without them, whose default has changed
#: since: the value such a saved run ran with. A saved config that lacks one of these is
#: completed with this value, not with today's default, so that it is resumed and analysed
#: under the physics it ran with.
ABSENT_MEANS: dict[tuple[str, str], Any] = {
    # Rapier's own default before issue 15's second round made it true.
    ("physics", "friction_in_bias_pass"): False,
}


def complete_absent(doc: dict[str, Any]) -> bool:
    """Sets in ``doc`` (a parsed config.toml) every key of ``ABSENT_MEANS`` it lacks to the
    value it ran with; whether it set any."""
    added = False
    for (section, key), value in ABSENT_MEANS.items():
        table = doc.setdefault(section, {})
        if isinstance(table, dict) and key not in table:
            table[key] = value
            added = True
    return added


def source_text(source: object) -> str:
    """A config argument of the native API that is not a ``str`` as TOML text: a path
    (``os.PathLike``) is read, a mapping is written; ConfigError for anything else (the
    native functions take a ``str`` as TOML text themselves)."""
    if isinstance(source, (os.PathLike, Mapping)):
        return dump_partial(to_dict(source))
    raise ConfigError(
        f"config must be TOML text (a str), a path (os.PathLike) or a mapping, "
        f"got a {type(source).__name__}"
    )
