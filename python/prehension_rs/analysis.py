"""Analysis of a finished (or running) evolution: its run directory, best genomes, replays
and the generalisation tests over object positions and over objects of other shapes and
sizes (SPEC.md section 7).

Every simulation runs in Rust through :class:`Evaluator`; this module only builds configs
(one per test condition), stacks the genomes into one population per call, and reduces the
per-trial results into tables. It never loops over genomes.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
import numpy.typing as npt

from prehension_rs._files import atomic_write_text
from prehension_rs._native import Config, ConfigError, Evaluator, model_info
from prehension_rs.config import ConfigSource, merge, trial_scene_object
from prehension_rs.run_dir import RunData, best_replication, load_genome, open_run

__all__ = [
    "OBJECT_COLUMNS",
    "POSITION_COLUMNS",
    "SIZE_COLUMNS",
    "RunData",
    "TrialReplay",
    "best_replication",
    "load_genome",
    "object_specs",
    "object_test",
    "open_run",
    "position_grid",
    "position_test",
    "replay_trial",
    "trial_kind",
    "trial_object",
    "trial_objects",
    "write_objects_csv",
    "write_positions_csv",
]

#: Columns of a ``positions_rep_XX.csv``: one row per (position, object) condition.
#: ``held_trials`` counts the trials that held the object (at least ``HELD_MIN_RUN_STEPS``
#: consecutive scored grasp steps and grasped at the last step), ``longest_grasp_run`` is
#: the longest run of consecutive grasp steps over the condition's trials and
#: ``min_distance_m`` its closest hand-object approach.
POSITION_COLUMNS: tuple[str, ...] = (
    "ix",
    "iy",
    "x_m",
    "y_m",
    "object",
    "trials",
    "fitness",
    "mean_trial_fitness",
    "grasped_trials",
    "grasp_rate",
    "mean_grasp_fraction",
    "held_trials",
    "held_rate",
    "longest_grasp_run",
    "min_distance_m",
    "mean_final_height_m",
    "fell_trials",
)

#: The columns of an object's sizes in a CSV: ``size_m[0]``, ``[1]``, ``[2]``.
SIZE_COLUMNS: tuple[str, ...] = ("size0_m", "size1_m", "size2_m")

#: Columns of an ``objects_rep_XX.csv``: one row per (object, trial). ``group`` is ``test``
#: for the ``[analysis] test_objects``, ``training`` for the sphere and cylinder of the
#: evolution's own trials; ``size0_m``, ``size1_m`` and ``size2_m`` are the numbers of the
#: object's ``size_m``, in its order, empty where the shape has fewer (sphere: radius;
#: cylinder: radius, height; box: x, y, z full lengths; capsule: radius, total length;
#: ellipsoid: radii x, y, z); ``fitness`` is the
#: trial's share of F (eq. 3), so an object's rows sum to F when it is in every trial;
#: ``longest_grasp_run``, ``grasped_at_end``, ``held`` and ``min_distance_m`` are the
#: trial's (``Evaluator.evaluate_trials``).
OBJECT_COLUMNS: tuple[str, ...] = (
    "group",
    "object",
    "shape",
    *SIZE_COLUMNS,
    "trial",
    "fitness",
    "grasp_steps",
    "grasped",
    "longest_grasp_run",
    "grasped_at_end",
    "held",
    "min_distance_m",
    "final_height_m",
    "fell",
    "diverged",
)


@dataclass(frozen=True)
class TrialReplay:
    """One trial of one of a run's genomes, recorded step by step (:func:`replay_trial`)."""

    #: ``Evaluator.record`` of the trial: its steps and its ``outcome``.
    record: Mapping[str, Any]
    #: The genome: its file's stem, or ``rXX`` for replication XX's best genome.
    label: str
    #: The trial's index.
    trial: int
    #: The trial's training object (``trials.objects``: ``"sphere"`` or ``"cylinder"``).
    object_kind: str
    #: The object the trial simulated (name, shape, size_m; a ``scene.test_object`` in
    #: place of the training object).
    object: dict[str, Any]
    #: The run's resolved config, as a dict.
    config: dict[str, Any]


def replay_trial(
    run: RunData,
    trial: int,
    *,
    genome_file: Optional[Union[str, os.PathLike[str]]] = None,
    replication: Optional[int] = None,
    threads: Optional[int] = None,
) -> TrialReplay:
    """Record trial ``trial`` of a genome of ``run``: the one in ``genome_file`` if given,
    else the best genome of ``replication`` (default: :func:`best_replication`).

    RunDirError for a missing or unfit genome; GenomeError if ``trial`` is not one of the
    config's trials (``run.n_trials``).
    """
    if genome_file is not None:
        genome = run.genome_file(genome_file)
        label = Path(genome_file).stem
    else:
        rep = replication if replication is not None else best_replication(run)
        genome = run.best_genome(rep)
        label = f"r{rep:02d}"
    record = Evaluator(run.config, threads).record(genome, trial)
    doc = run.config.to_dict()
    return TrialReplay(
        record=record,
        label=label,
        trial=trial,
        object_kind=trial_kind(doc, trial),
        object=trial_objects(run.config)[trial],
        config=doc,
    )


def position_grid(
    config: ConfigSource,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The x values (near to far) and y values (right to left) of the position test."""
    return _position_grid(Config(config).to_dict())


def _position_grid(
    doc: Mapping[str, Any],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    section = doc["analysis"]
    nx, ny = section["position_grid"]
    x0, x1 = section["position_x_m"]
    y0, y1 = section["position_y_m"]
    return np.linspace(x0, x1, int(nx)), np.linspace(y0, y1, int(ny))


#: Conditions per ``Evaluator.evaluate_conditions`` call: the progress bar's step.
_CONDITIONS_PER_CALL = 12


def _evaluate_conditions(
    configs: Sequence[Config],
    genomes: npt.NDArray[np.uint16],
    *,
    threads: Optional[int],
    desc: str,
    progress: bool,
) -> list[tuple[int, Mapping[str, Any]]]:
    """All ``genomes`` under each config, on one evaluator's pool
    (``Evaluator.evaluate_conditions``, a few conditions per call so that a progress bar
    counts them): per config, its number of trials and the per-trial results."""
    out: list[tuple[int, Mapping[str, Any]]] = []
    if not configs:
        return out
    evaluator = Evaluator(configs[0], threads)
    bar = _progress(len(configs), desc, progress)
    try:
        for start in range(0, len(configs), _CONDITIONS_PER_CALL):
            part = list(configs[start : start + _CONDITIONS_PER_CALL])
            for res in evaluator.evaluate_conditions(part, genomes):
                out.append((int(np.shape(res["fitness"])[1]), res))
            bar.update(len(part))
    finally:
        bar.close()
    return out


def position_test(
    config: ConfigSource,
    genomes: npt.NDArray[np.uint16],
    *,
    threads: Optional[int] = None,
    progress: bool = True,
) -> list[list[dict[str, Any]]]:
    """Evaluate ``genomes`` (k, n_params) at every grid position x every object of the
    config, each condition with the config's trials (starting postures).

    Returns, per genome, one row per condition (POSITION_COLUMNS), x-major then object.
    """
    doc = Config(config).to_dict()
    xs, ys = _position_grid(doc)
    objects: Sequence[str] = doc["trials"]["objects"]
    scored = max(int(doc["trials"]["steps"]) - int(doc["trials"]["score_from_step"]), 1)
    conditions = [
        (ix, iy, obj) for ix in range(len(xs)) for iy in range(len(ys)) for obj in objects
    ]
    configs = [
        Config(
            merge(
                doc,
                {
                    "scene": {"object_xy_m": [float(xs[ix]), float(ys[iy])]},
                    "trials": {"objects": [obj]},
                },
            )
        )
        for ix, iy, obj in conditions
    ]
    results = _evaluate_conditions(
        configs, genomes, threads=threads, desc="positions", progress=progress
    )
    rows: list[list[dict[str, Any]]] = [[] for _ in range(len(genomes))]
    for (ix, iy, obj), (n_trials, res) in zip(conditions, results):
        grasp = np.asarray(res["grasp_steps"]) > 0
        held = np.asarray(res["held"], dtype=bool)
        for k in range(len(genomes)):
            rows[k].append(
                {
                    "ix": ix,
                    "iy": iy,
                    "x_m": float(xs[ix]),
                    "y_m": float(ys[iy]),
                    "object": obj,
                    "trials": n_trials,
                    "fitness": float(res["total"][k]),
                    "mean_trial_fitness": float(np.mean(res["fitness"][k])),
                    "grasped_trials": int(grasp[k].sum()),
                    "grasp_rate": float(grasp[k].mean()),
                    "mean_grasp_fraction": float(np.mean(res["grasp_steps"][k]) / scored),
                    "held_trials": int(held[k].sum()),
                    "held_rate": float(held[k].mean()),
                    "longest_grasp_run": int(np.max(res["longest_grasp_run"][k])),
                    "min_distance_m": float(np.min(res["min_distance_m"][k])),
                    "mean_final_height_m": float(np.mean(res["final_height_m"][k])),
                    "fell_trials": int(np.sum(res["fell"][k])),
                }
            )
    return rows


def write_positions_csv(path: Union[str, os.PathLike[str]], rows: list[dict[str, Any]]) -> None:
    """Write one genome's position-test rows as CSV (header POSITION_COLUMNS)."""
    handle = io.StringIO(newline="")
    writer = csv.DictWriter(handle, fieldnames=POSITION_COLUMNS)
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(Path(path), handle.getvalue())


def object_specs(config: ConfigSource) -> list[dict[str, Any]]:
    """The objects of the object test (``[analysis] test_objects``), in config order: each a
    dict of ``name``, ``shape`` and ``size_m`` (a list of floats).

    ConfigError if there is none or two share a name (the name labels the CSV and figure).
    """
    return _object_specs(Config(config).to_dict())


def _object_specs(doc: Mapping[str, Any]) -> list[dict[str, Any]]:
    specs = doc["analysis"]["test_objects"]
    if not specs:
        raise ConfigError("analysis.test_objects is empty: there is no object to test")
    out = [_spec(s) for s in specs]
    names = [s["name"] for s in out]
    twice = next((n for n in names if names.count(n) > 1), None)
    if twice is not None:
        raise ConfigError(
            f"analysis.test_objects: the name {twice!r} is used by more than one object; "
            "each object needs a name of its own"
        )
    return out


def trial_objects(config: ConfigSource) -> list[dict[str, Any]]:
    """Each trial's object (a dict of name, shape, size_m) under ``config`` (TOML text), as
    the core simulates it (``model_info``'s ``scene.trial_objects``): the scene's
    ``test_object`` in every trial if it has one, else the training sphere or cylinder of
    ``trials.objects`` at the scene's sizes."""
    return [_spec(o) for o in model_info(config)["scene"]["trial_objects"]]


def trial_object(scene: Mapping[str, Any], kind: Optional[str]) -> dict[str, Any]:
    """The object (name, shape, size_m) of a trial whose own object is ``kind`` (``None``
    or anything but ``"cylinder"``: the sphere) under the config's ``[scene]``, as the core
    resolves it (``trial_objects``)."""
    doc = {
        "scene": dict(scene),
        "trials": {"objects": ["cylinder" if kind == "cylinder" else "sphere"]},
    }
    return trial_objects(doc)[0]


def trial_kind(doc: Mapping[str, Any], trial: int) -> str:
    """Trial ``trial``'s own training object (``"sphere"`` or ``"cylinder"``) under the config
    ``doc`` (a parsed TOML), as the core assigns it (``model_info``'s ``trial_objects``)."""
    kind: str = trial_scene_object(model_info(doc)["scene"], trial)["kind"]
    return kind


def _spec(table: Mapping[str, Any]) -> dict[str, Any]:
    return {
        "name": str(table["name"]),
        "shape": str(table["shape"]),
        "size_m": [float(v) for v in table["size_m"]],
    }


def object_test(
    config: ConfigSource,
    genomes: npt.NDArray[np.uint16],
    *,
    threads: Optional[int] = None,
    progress: bool = True,
) -> list[list[dict[str, Any]]]:
    """Evaluate ``genomes`` (k, n_params) with each object of ``[analysis] test_objects`` in
    every one of the config's trials (starting postures): one evaluation of all genomes per
    object, and the evolution's own trials (sphere and cylinder, any ``scene.test_object``
    removed) as a reference, one more evaluation.

    Returns, per genome, one row per (object, trial) (OBJECT_COLUMNS, with the sizes as one
    ``size_m`` list instead of SIZE_COLUMNS): the test objects in
    config order, trials in order, then the training group's trials.
    """
    base = Config(config).to_dict()
    # The test objects, then None: the training trials.
    specs: list[Optional[dict[str, Any]]] = [*_object_specs(base), None]
    # Per spec, ``config`` with it as the scene's test object (None: without one).
    conditions = []
    for spec in specs:
        doc = merge(base, {})  # a copy
        doc["scene"].pop("test_object", None)
        if spec is not None:
            doc["scene"]["test_object"] = dict(spec)
        conditions.append(Config(doc))
    results = _evaluate_conditions(
        conditions, genomes, threads=threads, desc="objects", progress=progress
    )
    rows: list[list[dict[str, Any]]] = [[] for _ in range(len(genomes))]
    for spec, condition, (n_trials, res) in zip(specs, conditions, results):
        trials = range(n_trials)
        # The core's objects: the test object in every trial, or the training ones.
        objects = trial_objects(condition)
        grasp_steps = np.asarray(res["grasp_steps"])
        for k in range(len(genomes)):
            for t, obj in zip(trials, objects):
                rows[k].append(
                    {
                        "group": "test" if spec else "training",
                        "object": obj["name"],
                        "shape": obj["shape"],
                        "size_m": list(obj["size_m"]),
                        "trial": t,
                        "fitness": float(res["fitness"][k, t]),
                        "grasp_steps": int(grasp_steps[k, t]),
                        "grasped": bool(grasp_steps[k, t] > 0),
                        "longest_grasp_run": int(res["longest_grasp_run"][k, t]),
                        "grasped_at_end": bool(res["grasped_at_end"][k, t]),
                        "held": bool(res["held"][k, t]),
                        "min_distance_m": float(res["min_distance_m"][k, t]),
                        "final_height_m": float(res["final_height_m"][k, t]),
                        "fell": bool(res["fell"][k, t]),
                        "diverged": bool(res["diverged"][k, t]),
                    }
                )
    return rows


def write_objects_csv(path: Union[str, os.PathLike[str]], rows: list[dict[str, Any]]) -> None:
    """Write object-test rows as CSV (header OBJECT_COLUMNS; a row's ``size_m`` list as the
    numbers of SIZE_COLUMNS, empty where it has fewer)."""
    handle = io.StringIO(newline="")
    writer = csv.DictWriter(handle, fieldnames=OBJECT_COLUMNS, extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        sizes = [float(v) for v in row["size_m"]]
        if len(sizes) > len(SIZE_COLUMNS):
            raise ValueError(f"an object has at most 3 sizes, got size_m = {sizes}")
        cells = dict(zip(SIZE_COLUMNS, sizes))
        writer.writerow({**row, **{k: cells.get(k, "") for k in SIZE_COLUMNS}})
    atomic_write_text(Path(path), handle.getvalue())


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int, desc: str, enabled: bool) -> Any:
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="cond", dynamic_ncols=True)
