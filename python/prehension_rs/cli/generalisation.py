"""The ``test`` commands: best genomes on conditions they did not evolve in, other object
positions (``test positions``, Figure 7) and other objects (``test objects``, Figures 8-9)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from prehension_rs._native import HELD_MIN_RUN_STEPS
from prehension_rs.cli._command import Command, Subcommands, no_arguments
from prehension_rs.cli._options import add_run_options, figs_dir
from prehension_rs.cli._output import PROG, fail
from prehension_rs.errors import RunDirError

if TYPE_CHECKING:
    from prehension_rs.analysis import RunData

__all__ = ["TEST"]


_BEST_HELP = (
    "instead of --replication: the N best finished replications (every generation of the "
    "budget done), ranked by their best genome's F re-evaluated from its genes, drawn side by "
    "side in {stem}.png and .svg (the paper's Figure {figure}: N = {n})"
)


def _positions_arguments(parser: argparse.ArgumentParser) -> None:
    add_run_options(
        parser,
        replications=True,
        best=_BEST_HELP.format(stem="positions_best", figure=7, n=3),
    )


def _objects_arguments(parser: argparse.ArgumentParser) -> None:
    add_run_options(
        parser,
        replications=True,
        best=_BEST_HELP.format(stem="objects_best", figure=9, n=7),
    )


def _tested_genomes(args: argparse.Namespace) -> tuple[RunData, list[int], Any, list[str]]:
    """The run, the replications to test, their best genomes (k, n_params) and, with
    ``--best``, each one's name in the side-by-side figure (else an empty list)."""
    from prehension_rs.analysis import open_run
    from prehension_rs.campaign import best_finished

    run = open_run(args.run_dir, args.overrides)
    names: list[str] = []
    genomes: list[Any] = []
    if args.best:
        ranked = best_finished(run, args.best, threads=args.threads)
        reps = [r["replication"] for r in ranked]
        genomes = [r["genome"] for r in ranked]  # the genes it was ranked by
        names = [
            f"replication {r['replication']}: F {r['f_again']:.3f}, held {r['held']}/{run.n_trials}"
            for r in ranked
        ]
        print(
            f"the {len(reps)} best finished replication{'s' if len(reps) != 1 else ''} "
            f"({args.best} asked), by F re-evaluated: " + "; ".join(names)
        )
    else:
        reps = args.replications if args.replications else list(run.replications)
    if not reps:
        raise RunDirError(f"{args.run_dir!r} has no replication (no rep_XX directory)")
    return run, reps, np.stack(genomes or [run.best_genome(rep) for rep in reps]), names


def _best_title(args: argparse.Namespace, names: list[str], what: str) -> str:
    k, s = len(names), "s" if len(names) != 1 else ""
    return (
        f"{Path(args.run_dir).name}: {what},\nthe best genome{s} of the {k} best finished "
        f"replication{s} ({args.best} asked)"
    )


def _run_positions(args: argparse.Namespace) -> int:
    from prehension_rs import plots
    from prehension_rs.analysis import position_grid, position_test, write_positions_csv

    out = figs_dir(args)
    run, reps, genomes, names = _tested_genomes(args)
    rows = position_test(run.config, genomes, threads=args.threads, progress=not args.no_progress)
    xs, ys = position_grid(run.config)
    out.mkdir(parents=True, exist_ok=True)
    for rep, genome_rows in zip(reps, rows):
        csv_path = out / f"positions_rep_{rep:02d}.csv"
        write_positions_csv(csv_path, genome_rows)
        figures = plots.plot_position_files(
            genome_rows,
            xs,
            ys,
            out,
            f"positions_rep_{rep:02d}",
            title=f"{Path(args.run_dir).name} replication {rep}: {len(xs)} x {len(ys)} "
            f"positions, {genome_rows[0]['trials']} trials each",
        )
        rate = np.mean([r["grasp_rate"] for r in genome_rows])
        held = np.mean([r["held_rate"] for r in genome_rows])
        print(
            f"replication {rep}: grasp rate {rate:.3f}, held rate {held:.3f} "
            f"over {len(genome_rows)} conditions"
        )
        for path in [csv_path, *figures]:
            print(f"wrote {path}")
    if names:
        trials = rows[0][0]["trials"]
        what = f"held rate at {len(xs)} x {len(ys)} positions, {trials} trials each"
        for path in plots.plot_best_positions(
            rows, names, xs, ys, out, "positions_best", title=_best_title(args, names, what)
        ):
            print(f"wrote {path}")
    return 0


def _run_objects(args: argparse.Namespace) -> int:
    from prehension_rs import plots
    from prehension_rs.analysis import object_test, write_objects_csv

    out = figs_dir(args)
    run, reps, genomes, names = _tested_genomes(args)
    rows = object_test(run.config, genomes, threads=args.threads, progress=not args.no_progress)
    out.mkdir(parents=True, exist_ok=True)
    for rep, genome_rows in zip(reps, rows):
        test = [r for r in genome_rows if r["group"] == "test"]
        training = [r for r in genome_rows if r["group"] == "training"]
        stem = f"objects_rep_{rep:02d}"
        written = [out / f"{stem}.csv", out / f"{stem}_training.csv"]
        write_objects_csv(written[0], test)
        write_objects_csv(written[1], training)
        n_objects = len({r["object"] for r in test})
        n_trials = len(test) // max(n_objects, 1)
        objects = f"{n_objects} test object{'s' if n_objects != 1 else ''}"
        written += plots.plot_objects(
            genome_rows,
            out,
            stem,
            title=f"{Path(args.run_dir).name} replication {rep}: {objects}, {n_trials} trials each",
        )
        rate = np.mean([r["grasped"] for r in test])
        held = np.mean([r["held"] for r in test])
        reference = np.mean([r["grasped"] for r in training])
        held_reference = np.mean([r["held"] for r in training])
        print(
            f"replication {rep}: grasp rate {rate:.3f}, held rate {held:.3f} over {objects} x "
            f"{n_trials} trials (the evolution's own trials: {reference:.3f}, held "
            f"{held_reference:.3f})"
        )
        for path in written:
            print(f"wrote {path}")
    if names:
        what = "held rate per object"
        for path in plots.plot_best_objects(
            rows, names, out, "objects_best", title=_best_title(args, names, what)
        ):
            print(f"wrote {path}")
    return 0


def _run_missing(args: argparse.Namespace) -> int:
    return fail(f"test needs a name: positions or objects; see {PROG} test --help")


POSITIONS = Command(
    "positions",
    help="Figure 7: object positions on a grid x objects x the config's trials",
    description="Evaluate the best genome of each replication with the object at every "
    "point of the [analysis] grid (position_grid, position_x_m, position_y_m) x every "
    "object x the config's trials; writes positions_rep_KK.csv (one row per condition) "
    "and positions_rep_KK.png and .svg (per object, heat maps of the grasp rate and of the "
    "held rate: "
    f"trials with at least {HELD_MIN_RUN_STEPS} consecutive grasp steps and a grasp at the "
    "last step).",
    add_arguments=_positions_arguments,
    run=_run_positions,
)

OBJECTS = Command(
    "objects",
    help="Figure 9: objects of other shapes and sizes x the config's trials",
    description="Evaluate the best genome of each replication with every object of "
    "[analysis] test_objects (sphere, cylinder, box, capsule or ellipsoid, each in place "
    "of the sphere and cylinder) in every one of the config's trials, and with the "
    "evolution's own sphere and cylinder as a reference; writes objects_rep_KK.csv (one "
    "row per test object x trial), objects_rep_KK_training.csv (the reference trials) "
    "and objects_rep_KK.png and .svg (per object, the grasp rate, held rate and fitness "
    'F). Other objects: --set \'analysis.test_objects=[{ name = "cube", shape = "box", size_m '
    "= [0.04, 0.04, 0.04] }]' (sizes as `prehension-rs config` documents them).",
    add_arguments=_objects_arguments,
    run=_run_objects,
)

TEST = Command(
    "test",
    help="test best genomes on conditions they did not evolve in",
    description="Generalisation tests of the best genomes: other object positions "
    "(Figure 7 of the paper) and other objects (Figures 8-9).",
    add_arguments=no_arguments,
    run=_run_missing,
    subcommands=Subcommands("test", "TEST", "which test", (POSITIONS, OBJECTS)),
)
