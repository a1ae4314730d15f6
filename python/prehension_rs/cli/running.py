"""The commands that run evolutions or a champion: ``evolve``, ``study`` and ``demo``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Optional

import numpy as np

from prehension_rs._files import default_dir, make_dir
from prehension_rs._native import Config, ConfigError, Evaluator, PrehensionError, __version__
from prehension_rs.cli._command import Command
from prehension_rs.cli._options import (
    add_animation_options,
    add_config_options,
    add_progress_option,
    add_threads_option,
    add_trial_option,
    config_file,
    int_at_least,
    nonempty,
    one_of,
    replay_options,
    threads_here,
)
from prehension_rs.cli._output import PROG, fail
from prehension_rs.config import merge_layers

__all__ = ["DEMO", "EVOLVE", "STUDY"]


def _study_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("study_file", type=nonempty, metavar="STUDY.toml", help="the study file")
    parser.add_argument(
        "--out", required=True, type=nonempty, metavar="DIR", help="directory of the runs"
    )
    add_threads_option(parser)
    add_progress_option(parser)


def _run_study(args: argparse.Namespace) -> int:
    from prehension_rs import plots
    from prehension_rs.analysis import open_run
    from prehension_rs.study import load_study, markdown_table, run_study, write_study

    study = load_study(args.study_file)
    rows = run_study(study, args.out, threads=args.threads, progress=not args.no_progress)
    if rows is None:
        print(
            f"stopped before the end; everything is saved in {args.out}. "
            "Run the same command again to continue."
        )
        return 0
    written = write_study(rows, args.out)
    histories = {}
    for cond in study.conditions:
        run = open_run(Path(args.out) / cond.name)
        histories[cond.name] = {rep: run.history(rep) for rep in run.replications}
    written += plots.plot_study(
        histories,
        args.out,
        title=f"Controlled runs: {Path(args.study_file).stem}",
        formats=("png",),
    )
    sys.stdout.write(markdown_table(rows))
    for path in written:
        print(f"wrote {path}")
    return 0


def _evolve_arguments(parser: argparse.ArgumentParser) -> None:
    add_config_options(parser, resume=True)
    parser.add_argument(
        "--out",
        required=True,
        type=nonempty,
        metavar="DIR",
        help="output directory (one run at a time: a second process on it is refused)",
    )
    parser.add_argument("--seed", type=int_at_least(0), help="base seed (evolution.seed)")
    parser.add_argument(
        "--replications", type=int_at_least(1), metavar="N", help="evolution.replications"
    )
    parser.add_argument(
        "--generations", type=int_at_least(1), metavar="N", help="evolution.generations"
    )
    add_threads_option(parser, "; with --backend ray, the threads of each actor", here=False)
    parser.add_argument(
        "--resume", action="store_true", help="continue the run saved in --out from its checkpoints"
    )
    parser.add_argument(
        "--from",
        dest="from_run",
        type=nonempty,
        metavar="RUN_DIR",
        help="start from the last population of a replication of the run in RUN_DIR instead "
        "of a random one (recorded in --out/origin.json; a resume needs no --from)",
    )
    parser.add_argument(
        "--from-replication",
        type=int_at_least(0),
        default=None,
        metavar="K",
        help="with --from: the replication whose population is taken (default 0)",
    )
    add_progress_option(parser)
    _backend_arguments(parser)


def _backend_arguments(parser: argparse.ArgumentParser) -> None:
    """Where evolve's genomes are evaluated, and how many replications at once."""
    parser.add_argument(
        "--backend",
        type=one_of("local", "ray"),
        default="local",
        metavar="local|ray",
        help="where genomes are evaluated: this machine's pool (default) or a Ray cluster "
        "(pip install 'prehension-rs[ray]'); results are identical",
    )
    parser.add_argument(
        "--address",
        metavar="auto|HOST:PORT",
        help="with --backend ray: the cluster's head (default: RAY_ADDRESS or the cluster "
        "started on this machine, else a new local one)",
    )
    parser.add_argument(
        "--actors",
        type=int_at_least(1),
        metavar="N",
        help="with --backend ray: number of actors, each with --threads threads "
        "(default: one per node with all its CPUs)",
    )
    parser.add_argument(
        "--concurrent",
        type=int_at_least(1),
        default=1,
        metavar="K",
        help="evolve up to K replications in lockstep, their genomes evaluated in one batch "
        "per generation (default 1: one after the other); results are identical",
    )


def _check_resumed_preset(args: argparse.Namespace, preset: str, doc: dict[str, Any]) -> None:
    """A ``--preset`` given on ``--resume`` names the whole run: ConfigError unless the
    preset, with ``--config``, ``--set`` (``doc``, the layers merged) and the budget options
    over it, is the run's saved config in every key but the budget (which may grow) and the
    schedule, as a resume checks them (a preset's file states only what differs from the
    defaults, so laid over the saved config alone, ``--preset paper`` would say nothing)."""
    from prehension_rs._inputs import read_text
    from prehension_rs.evolve import resolve_run_config
    from prehension_rs.run_dir import CONFIG_FILE
    from prehension_rs.run_dir.checkpoint import resume_identity

    saved = Path(args.out) / CONFIG_FILE
    if not saved.is_file():
        return  # evolve says what is missing
    # The budget and seed that neither an option nor a layer states again are the run's own
    # (a run started with `--generations 500` is not refused for the paper's default 400);
    # one a layer states (quick's 15 generations) is held to the resume's rules.
    try:
        evolution = Config(read_text(saved, what="config", error=ConfigError)).get("evolution")
    except (OSError, UnicodeDecodeError, PrehensionError):
        return  # evolve says what is wrong with the saved config
    stated = doc.get("evolution", {})  # what the preset, --config and --set say
    given = {"replications": args.replications, "generations": args.generations, "seed": args.seed}
    full = resolve_run_config(
        doc,
        **{
            key: evolution[key] if value is None and key not in stated else value
            for key, value in given.items()
        },
    )
    try:
        resume_identity(saved, full)
    except ConfigError as exc:
        raise ConfigError(
            f"--preset {preset} does not describe the run being resumed: {exc} (or without "
            "--preset)"
        ) from None


def _run_evolve(args: argparse.Namespace) -> int:
    from prehension_rs.evolve import describe_result, evolve

    if args.from_replication is not None and args.from_run is None:
        raise ConfigError("--from-replication is only used with --from RUN_DIR")
    if args.backend == "local":
        for option, value in (("--address", args.address), ("--actors", args.actors)):
            if value is not None:
                raise ConfigError(f"{option} is only used with --backend ray")
        refused = threads_here(args.threads)
        if refused:
            raise ConfigError(f"--threads {args.threads}: {refused}")
    # The evaluations after the run are this machine's: a Ray actor's threads may be more.
    local_threads = args.threads if threads_here(args.threads) is None else None
    # A resume applies only what is given over the run's saved config.
    preset = args.preset if args.resume or args.preset is not None else "paper"
    doc = merge_layers(preset, config_file(args.config), args.overrides)
    if args.resume and preset is not None:
        _check_resumed_preset(args, preset, doc)
    summary = evolve(
        doc,
        args.out,
        replications=args.replications,
        generations=args.generations,
        seed=args.seed,
        threads=args.threads,
        resume=args.resume,
        progress=not args.no_progress,
        backend=args.backend,
        address=args.address,
        actors=args.actors,
        concurrent=args.concurrent,
        from_run=args.from_run,
        from_replication=0 if args.from_replication is None else args.from_replication,
    )
    args.saved_in = args.out  # for a message if standard output fails from here on
    best = summary.get("best") or {}
    # How each replication's best genome does, in the terms of a hold (not a flick).
    for result in summary.get("results", []):
        print(describe_result(result))
    if summary.get("complete"):
        print(
            f"done: best fitness {best.get('fitness', float('nan')):.6f} "
            f"(replication {best.get('replication')}); results in {args.out}"
        )
    else:
        print(
            f"stopped before the end; everything is saved in {args.out}. "
            f"Continue with: {PROG} evolve --out {args.out} --resume"
        )
    if best.get("replication") is not None:
        _print_next_commands(args.out, int(best["replication"]), local_threads)
    if summary.get("complete"):
        from prehension_rs.report import run_report, write_report_quietly

        written = write_report_quietly(
            args.out,
            lambda: run_report(args.out, threads=local_threads, command=args.command_line),
        )
        if written is not None:
            print(f"wrote {written}")
    return 0


def _print_next_commands(out: str, replication: int, threads: Optional[int]) -> None:
    """What to look at next, with the best genome's best trial filled in (that genome's
    trials evaluated once more: a second or so)."""
    from prehension_rs.analysis import open_run

    run = open_run(out)
    genome = run.best_genome(replication)
    per_trial = Evaluator(run.config, threads).evaluate_trials(genome[None, :])["fitness"][0]
    trial = int(np.argmax(per_trial))
    print("next:")
    print(f"  {PROG} plot {out}                      # Figure 5: fitness per generation")
    print(
        f"  {PROG} replay {out} --replication {replication} --trial {trial}"
        f"   # its best trial (F {per_trial[trial] * len(per_trial):.3f} of 1)"
    )
    print(f"  {PROG} test objects {out} --replication {replication}")


def _demo_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out",
        type=nonempty,
        metavar="DIR",
        help="where to write the replay files (default: ./demo, which must not be a symlink)",
    )
    add_trial_option(parser, "the trial to replay (default: the held trial with the highest F)")
    add_threads_option(parser)
    add_animation_options(parser, every=8)
    add_progress_option(parser)


def _run_demo(args: argparse.Namespace) -> int:
    from prehension_rs.analysis import trial_kind, trial_objects
    from prehension_rs.demo import champion, format_table, trial_table
    from prehension_rs.replay_files import hold_text, write_replay_files

    out = Path(args.out) if args.out else default_dir(Path("demo"), "remove it, or pass --out DIR")
    best = champion()
    rows = trial_table(best.config, best.genome, args.threads)
    n = len(rows)
    f = sum(float(row["trial_f"]) for row in rows) / n
    held = sum(row["held"] == "yes" for row in rows)
    print(
        f"The champion shipped with {PROG} {__version__} (results/paper, replication 0), "
        f"evaluated now from its {best.genome.size} genes: F = {f:.5f}, held in {held}/{n} "
        "trials"
    )
    print(format_table(rows))
    if args.trial is None:
        ranked = sorted(rows, key=lambda r: (r["held"] == "yes", float(r["trial_f"])))
        trial = int(ranked[-1]["trial"])
    elif args.trial >= n:
        return fail(f"--trial {args.trial} is out of range: the champion has trials 0..{n - 1}")
    else:
        trial = args.trial
    record = Evaluator(best.config, args.threads).record(best.genome, trial)
    doc = Config(best.config).to_dict()
    obj = trial_objects(best.config)[trial]["name"]
    title = (
        f"champion, trial {trial} ({obj}), trial F {n * float(record['outcome']['fitness']):.3f}"
        f" of 1; {hold_text(record['outcome'])}"
    )
    make_dir(out)
    stem = out / f"champion_t{trial:02d}"
    kind = trial_kind(doc, trial)
    for path in write_replay_files(record, stem, title, doc, kind, **replay_options(args)):
        print(f"wrote {path}")
    from prehension_rs.report import champion_report, write_report_quietly

    report = write_report_quietly(
        out,
        lambda: champion_report(
            trial=trial, threads=args.threads, command=args.command_line, rows=rows
        ),
    )
    if report is not None:
        print(f"wrote {report}")
    return 0


STUDY = Command(
    "study",
    help="controlled runs: one evolution per condition of a study file, several seeds each",
    description="Run (or resume) every condition of STUDY.toml as an evolve run in "
    "OUT/<condition>, with the same seeds, then evaluate each replication's last best "
    "genome again from its genes under the study's measure overlay and write "
    "OUT/study.csv, OUT/study.md (one line per condition) and OUT/study.png. Ctrl-C stops "
    "at a generation boundary; running the same command again continues. See "
    "docs/science.md for the file's format and docs/study/ for the studies run here.",
    add_arguments=_study_arguments,
    run=_run_study,
)

EVOLVE = Command(
    "evolve",
    help="run the paper's evolution (resumable)",
    description="Run the paper's truncation GA (each generation the evolution.parents best "
    "genomes make evolution.copies_per_parent copies each, the first intact, the others "
    "mutated bit by bit; the paper: 20 x 5) for each replication, "
    "writing history.csv, best genomes, checkpoints and a summary to --out. "
    "Ctrl-C stops at the next generation boundary; --resume continues.",
    add_arguments=_evolve_arguments,
    run=_run_evolve,
)

DEMO = Command(
    "demo",
    help="replay the evolved champion shipped with the package (about 30 s)",
    description="Evaluate the champion that ships with the package (the best genome of "
    "the project's campaign, with the config it evolved under) in every trial, print a "
    "table per trial (object, first grasp step, grasp steps, longest run, held, lift, "
    "the trial's F), and write the replay of one trial to --out: a time-series PNG, "
    "snapshots, an animated GIF, a glTF file and report.html (the report command's "
    "page of the champion: its trials and a 3-D view of the replayed one).",
    add_arguments=_demo_arguments,
    run=_run_demo,
)
