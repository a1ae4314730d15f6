"""Controlled runs: the same evolution under a few conditions, several seeds each.

A study file (TOML) names a preset, the number of replications (seeds) per condition, a
``base`` overlay applied to every condition, a ``measure`` overlay and the conditions, each
an overlay of its own::

    [study]
    preset = "quick"
    replications = 3
    base = { trials = { count = 2 }, evolution = { generations = 30 } }
    measure = { trials = { grasp_rule = "contact" } }

    [conditions.paper]
    [conditions.with_hand]
    trials = { grasp_rule = "with_hand" }

Each condition is one ``evolve`` run in ``OUT/<name>`` (all with the same seeds, so that
replication r of every condition starts from the same generator). When they are done, the
last best genome of every replication is evaluated again from its genes under its
condition's config with ``measure`` laid over it, so that conditions that change the
fitness itself (a stricter grasp rule) are compared by one yardstick. The table has one row
per condition and replication (:func:`write_study`). An interrupted study resumes where it
stopped (each run resumes from its checkpoints).
"""

from __future__ import annotations

import csv
import io
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np

from prehension_rs._files import atomic_write_text, check_path, default_dir, make_dir
from prehension_rs._inputs import read_text
from prehension_rs._native import Config, ConfigError, Evaluator, model_info
from prehension_rs._native import merge_layers as _merge_layers
from prehension_rs.config import PRESETS, merge, merge_layers
from prehension_rs.errors import CheckpointError, RunDirError
from prehension_rs.evolve import evolve
from prehension_rs.run_dir import CONFIG_FILE, open_run
from prehension_rs.run_dir.layout import enclosing_run, holds_results, is_run_dir

__all__ = ["Condition", "Study", "load_study", "run_study", "summarise", "write_study"]

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
_STUDY_KEYS = ("preset", "replications", "base", "measure")
#: The study's own files in OUT (``study.csv``, ``study.md``, ``study.png``): no condition's
#: directory may take their names (compared in lower case, for case-blind file systems).
_OWN_FILES = "study."

#: Columns of ``study.csv``, one row per condition and replication.
COLUMNS: tuple[str, ...] = (
    "condition",
    "replication",
    "generations_done",
    "best_fitness",
    "measured_fitness",
    "grasped_trials",
    "held_trials",
    "longest_grasp_run",
    "min_distance_m",
    "trials",
)


@dataclass(frozen=True)
class Condition:
    """One condition of a study: its name and its partial config (preset, base, own)."""

    name: str
    config: dict[str, Any]


@dataclass(frozen=True)
class Study:
    """A parsed study file."""

    replications: int
    conditions: tuple[Condition, ...]
    #: Overlay on each condition's config for the re-evaluation of its best genomes.
    measure: dict[str, Any]


def load_study(path: Union[str, os.PathLike[str]]) -> Study:
    """Read and check a study file; ConfigError (one line, naming the key) if it is bad.

    Every condition's config (and with ``measure`` over it) is resolved, so validated, by
    Rust here, so that a bad key stops the study before anything runs.
    """
    check_path(path, "study file", ConfigError)
    shown = os.fspath(path)
    try:
        text = read_text(path, what="study file", error=ConfigError)
    except OSError as exc:
        raise ConfigError(f"study file {shown!r} cannot be read: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"study file {shown!r} is not UTF-8 text") from None
    doc: dict[str, Any] = _merge_layers([(f"study file {shown!r}", text)])
    unknown = sorted(set(doc) - {"study", "conditions"})
    if unknown:
        raise ConfigError(
            f"study file {shown!r}: unknown section {unknown[0]!r}; allowed: study, conditions"
        )
    head = doc.get("study", {})
    if not isinstance(head, Mapping):
        raise ConfigError(f"study file {shown!r}: study must be a table")
    unknown = sorted(set(head) - set(_STUDY_KEYS))
    if unknown:
        raise ConfigError(
            f"study file {shown!r}: unknown key study.{unknown[0]}; allowed: "
            f"{', '.join(_STUDY_KEYS)}"
        )
    preset = head.get("preset", "paper")
    if preset not in PRESETS:
        raise ConfigError(
            f"study file {shown!r}: study.preset must be one of {', '.join(PRESETS)}, "
            f"got {preset!r}"
        )
    reps = head.get("replications", 3)
    if isinstance(reps, bool) or not isinstance(reps, int) or not 1 <= reps <= 100:
        raise ConfigError(
            f"study file {shown!r}: study.replications must be an integer from 1 to 100, "
            f"got {reps!r}"
        )
    tables = {}
    for key in ("base", "measure"):
        value = head.get(key, {})
        if not isinstance(value, Mapping):
            raise ConfigError(f"study file {shown!r}: study.{key} must be a table of config")
        tables[key] = dict(value)
    conditions = doc.get("conditions")
    if not isinstance(conditions, Mapping) or not conditions:
        raise ConfigError(
            f"study file {shown!r}: conditions must hold at least one [conditions.NAME] table"
        )
    _refuse_keys(shown, "study.base", tables["base"], ("replications",))
    base = merge_layers(preset, tables["base"])
    base = merge(base, {"evolution": {"replications": reps}})
    out = []
    for name, overlay in conditions.items():
        if not _NAME.fullmatch(name):
            raise ConfigError(
                f"study file {shown!r}: condition name {name!r} must be 1-64 letters, digits, "
                "'_', '.' or '-' (it names a directory)"
            )
        if name.lower().startswith(_OWN_FILES):
            raise ConfigError(
                f"study file {shown!r}: condition name {name!r} would be a file of the study's "
                "own (study.csv, study.md, study.png); choose a name that does not start with "
                "'study.'"
            )
        if not isinstance(overlay, Mapping):
            raise ConfigError(f"study file {shown!r}: conditions.{name} must be a table")
        _refuse_keys(shown, f"conditions.{name}", overlay, ("replications", "seed"))
        config = merge(base, overlay)
        resolved = []
        for what, doc_ in (("", config), (" with study.measure", merge(config, tables["measure"]))):
            try:
                resolved.append(_resolve(doc_))
            except ConfigError as exc:
                raise ConfigError(f"study file {shown!r}: conditions.{name}{what}: {exc}") from None
        # The evolved genes are measured under study.measure: it must keep their layout.
        own, measured = (int(model_info(text)["n_params"]) for text in resolved)
        if own != measured:
            raise ConfigError(
                f"study file {shown!r}: study.measure changes the genome of conditions.{name} "
                f"from {own} to {measured} parameters, so its evolved genes cannot be measured "
                "under it; measure may change the trials, scene or physics, not the network"
            )
        out.append(Condition(name=name, config=config))
    return Study(replications=reps, conditions=tuple(out), measure=tables["measure"])


def _refuse_keys(shown: str, where: str, overlay: Mapping[str, Any], keys: Sequence[str]) -> None:
    """ConfigError if ``overlay`` sets one of the ``[evolution]`` ``keys``: every condition
    runs study.replications replications from the same seeds, which a condition (or the
    base, whose replications study.replications overrides) must not change."""
    evolution = overlay.get("evolution")
    if not isinstance(evolution, Mapping):
        return  # not a table: the config's own validation names it
    for key in keys:
        if key in evolution:
            raise ConfigError(
                f"study file {shown!r}: {where} sets evolution.{key}; every condition runs "
                "study.replications replications from the same seeds (set study.replications, "
                "or the seed in study.base)"
            )


def _resolve(doc: Mapping[str, Any]) -> Config:
    return Config(doc)


def run_study(
    study: Study,
    out_dir: Union[str, os.PathLike[str]],
    *,
    threads: Optional[int] = None,
    progress: bool = True,
) -> Optional[list[dict[str, Any]]]:
    """Run (or resume) every condition in ``out_dir/<name>``, then measure their best
    genomes; returns the rows of the table, or None if a run was interrupted (Ctrl-C: run
    the study again to continue)."""
    out = Path(out_dir)
    inside = out if out.is_dir() and is_run_dir(out) else enclosing_run(out)
    if inside is not None:
        where = "is" if inside == out else f"is inside {os.fspath(inside)!r},"
        raise RunDirError(
            f"--out {os.fspath(out)!r} {where} a run directory of evolve: a study writes its "
            "conditions' runs in a directory of its own; choose another --out"
        )
    # The conditions' directories are named by the study, not the user: a symlink planted
    # at one would send a whole run into the directory it points to.
    for cond in study.conditions:
        default_dir(out / cond.name, f"remove it, or give another --out than {os.fspath(out)!r}")
    for cond in study.conditions:
        run_dir = out / cond.name
        resume = (run_dir / CONFIG_FILE).is_file()
        found = holds_results(run_dir)
        if found and not resume:
            raise RunDirError(
                f"condition {cond.name!r}: {os.fspath(run_dir)!r} holds results "
                f"({', '.join(found[:3])}) but no config.toml: not a run of this study; move "
                f"it away, or give another --out than {os.fspath(out)!r}"
            )
        try:
            summary = evolve(
                cond.config, run_dir, threads=threads, resume=resume, progress=progress
            )
        except (ConfigError, RunDirError, CheckpointError) as exc:
            # Which condition's run refused: a study runs several.
            raise type(exc)(f"condition {cond.name!r} ({os.fspath(run_dir)!r}): {exc}") from None
        if not summary.get("complete"):
            return None
    return measure_study(study, out, threads=threads)


def measure_study(
    study: Study, out_dir: Union[str, os.PathLike[str]], *, threads: Optional[int] = None
) -> list[dict[str, Any]]:
    """Re-evaluate the last best genome of every replication of every condition, from its
    genes, under the condition's config with ``study.measure`` over it."""
    rows = []
    for cond in study.conditions:
        run = open_run(Path(out_dir) / cond.name)
        config = _resolve(merge(run.config.to_dict(), study.measure))
        evaluator = Evaluator(config, threads)
        for rep in run.replications:
            history, genome = run.champion(rep)
            d = evaluator.evaluate_trials(genome[None, :])
            rows.append(
                {
                    "condition": cond.name,
                    "replication": rep,
                    "generations_done": len(history["best"]),
                    "best_fitness": float(history["best"][-1]),
                    "measured_fitness": float(d["total"][0]),
                    "grasped_trials": int(np.count_nonzero(d["grasp_steps"][0])),
                    "held_trials": int(np.count_nonzero(d["held"][0])),
                    "longest_grasp_run": int(d["longest_grasp_run"][0].max()),
                    "min_distance_m": float(d["min_distance_m"][0].min()),
                    "trials": int(d["held"].shape[1]),
                }
            )
    return rows


def summarise(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One line per condition, in the order of ``rows``: the seeds' values as lists and the
    mean of the measured fitness."""
    order: list[str] = []
    by: dict[str, list[Mapping[str, Any]]] = {}
    for row in rows:
        if row["condition"] not in by:
            order.append(row["condition"])
        by.setdefault(row["condition"], []).append(row)
    out = []
    for name in order:
        rs = by[name]
        out.append(
            {
                "condition": name,
                "seeds": len(rs),
                "trials": rs[0]["trials"],
                "generations": [r["generations_done"] for r in rs],
                "best_fitness": [r["best_fitness"] for r in rs],
                "measured_fitness": [r["measured_fitness"] for r in rs],
                "mean_measured_fitness": float(np.mean([r["measured_fitness"] for r in rs])),
                "grasped_trials": [r["grasped_trials"] for r in rs],
                "held_trials": [r["held_trials"] for r in rs],
                "longest_grasp_run": [r["longest_grasp_run"] for r in rs],
            }
        )
    return out


def markdown_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The per-condition summary as a Markdown table (values per seed, in seed order)."""

    def nums(values: Sequence[float], fmt: str) -> str:
        return ", ".join(format(v, fmt) for v in values)

    lines = [
        "| condition | seeds | best F (own rule) | F re-measured | mean | grasped trials "
        "| held trials | longest grasp run |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in summarise(rows):
        n = s["trials"]
        lines.append(
            f"| {s['condition']} | {s['seeds']} | {nums(s['best_fitness'], '.4f')} "
            f"| {nums(s['measured_fitness'], '.4f')} | {s['mean_measured_fitness']:.4f} "
            f"| {nums(s['grasped_trials'], 'd')} of {n} | {nums(s['held_trials'], 'd')} of {n} "
            f"| {nums(s['longest_grasp_run'], 'd')} |"
        )
    return "\n".join(lines) + "\n"


def write_study(
    rows: Sequence[Mapping[str, Any]], out_dir: Union[str, os.PathLike[str]]
) -> list[Path]:
    """``study.csv`` (every row) and ``study.md`` (the per-condition table) in ``out_dir``."""
    out = Path(out_dir)
    make_dir(out)
    path_csv, path_md = out / "study.csv", out / "study.md"
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows({k: row[k] for k in COLUMNS} for row in rows)
    atomic_write_text(path_csv, buffer.getvalue())
    atomic_write_text(path_md, markdown_table(rows))
    return [path_csv, path_md]
