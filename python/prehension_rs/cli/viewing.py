"""The commands that look at a run: ``plot``, ``table``, ``replay``, ``behaviour`` and
``report`` (the generalisation tests are in :mod:`.generalisation`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from prehension_rs._files import check_out_file
from prehension_rs.cli._command import Command
from prehension_rs.cli._options import (
    add_animation_options,
    add_genome_option,
    add_replication_option,
    add_run_dir,
    add_run_options,
    add_set_option,
    add_threads_option,
    add_trial_option,
    chosen_genome,
    figs_dir,
    int_at_least,
    nonempty,
    replay_options,
    trial_choice,
)
from prehension_rs.cli._output import fail

__all__ = ["BEHAVIOUR", "PLOT", "REPLAY", "REPORT", "TABLE"]


def _plot_arguments(parser: argparse.ArgumentParser) -> None:
    add_run_options(parser, threads=False)


def _run_plot(args: argparse.Namespace) -> int:
    from prehension_rs import plots
    from prehension_rs.analysis import open_run

    run = open_run(args.run_dir, args.overrides)
    histories = run.histories()
    missing = [rep for rep in run.replications if rep not in histories]
    if not histories:
        return fail(f"{args.run_dir!r} has no generation in any rep_XX/history.csv")
    written = plots.plot_fitness(
        histories,
        figs_dir(args),
        title=f"Fitness per generation: {Path(args.run_dir).name}",
        n_trials=run.n_trials,
    )
    if missing:
        print(
            f"plotted replications {', '.join(str(r) for r in histories)}; not plotted "
            f"(no generation in history.csv yet): {', '.join(str(r) for r in missing)}"
        )
    for path in written:
        print(f"wrote {path}")
    return 0


def _table_arguments(parser: argparse.ArgumentParser) -> None:
    add_run_dir(parser)
    add_set_option(
        parser,
        "override one key of the run's config.toml for the re-evaluation (e.g. "
        "trials.grasp_rule=with_hand); repeatable",
    )
    add_threads_option(parser)


def _run_table(args: argparse.Namespace) -> int:
    from prehension_rs.analysis import open_run
    from prehension_rs.campaign import (
        format_behaviour_markdown,
        format_markdown,
        replication_table,
    )

    run = open_run(args.run_dir, args.overrides)
    rows = replication_table(run, args.threads)
    if not rows:
        return fail(f"{args.run_dir!r} has no replication with a generation yet")
    print(format_markdown(rows))
    print()
    print(format_behaviour_markdown(rows))
    return 0


def _replay_arguments(parser: argparse.ArgumentParser) -> None:
    add_run_options(parser)
    add_replication_option(parser)
    parser.add_argument(
        "--trial",
        type=trial_choice,
        default="best",
        metavar="I|best|worst|first-failed",
        help="the trial to replay: its index, or best (the held trial with the highest F of "
        "trial, else the highest), worst (the lowest among those not held, else among all) "
        "or first-failed (the first trial not held; exit 2 if every trial held) "
        "(default: best)",
    )
    add_genome_option(parser, "replay")
    add_animation_options(parser)


def _run_replay(args: argparse.Namespace) -> int:
    from prehension_rs.analysis import open_run, replay_trial
    from prehension_rs.replay_files import hold_text, trial_score_text, write_replay_files
    from prehension_rs.trial_choice import format_trial_rows, pick_trial, trial_rows

    run = open_run(args.run_dir, args.overrides)
    if isinstance(args.trial, int) and args.trial >= run.n_trials:
        return fail(
            f"--trial {args.trial} is out of range: the config has trials 0..{run.n_trials - 1}"
        )
    genome, label, rep = chosen_genome(run, args)
    out = figs_dir(args)
    rows = trial_rows(run.config, genome, args.threads)
    trial = pick_trial(rows, args.trial)
    if trial is None:
        return fail(
            f"--trial first-failed: {label} held the object in all {len(rows)} trials, so no "
            "trial failed (--trial worst gives its lowest-scoring one)"
        )
    f = sum(float(r["f_share"]) for r in rows)
    held = sum(r["held"] == "yes" for r in rows)
    print(f"{Path(args.run_dir).name} {label}: F = {f:.5f}, held in {held}/{len(rows)} trials")
    print(format_trial_rows(rows, mark=trial))
    replay = replay_trial(
        run, trial, genome_file=args.genome, replication=rep, threads=args.threads
    )
    outcome = replay.record["outcome"]
    title = (
        f"{Path(args.run_dir).name} {replay.label}, trial {trial} ({replay.object['name']}): "
        f"{trial_score_text(float(outcome['fitness']), run.n_trials)}; {hold_text(outcome)}"
    )
    stem = out / f"replay_{replay.label}_t{trial:02d}"
    for path in write_replay_files(
        replay.record, stem, title, replay.config, replay.object_kind, **replay_options(args)
    ):
        print(f"wrote {path}")
    return 0


def _behaviour_arguments(parser: argparse.ArgumentParser) -> None:
    add_run_options(parser, threads=False)
    add_replication_option(parser)
    add_genome_option(parser, "measure", "; the files are then named after it")
    add_threads_option(parser)


def _run_behaviour(args: argparse.Namespace) -> int:
    from prehension_rs.analysis import open_run
    from prehension_rs.behaviour import plot_behaviour, record_behaviour, write_behaviour_csv
    from prehension_rs.behaviour_table import format_behaviour, format_behaviour_summary

    run = open_run(args.run_dir, args.overrides)
    genome, label, _ = chosen_genome(run, args)
    out = figs_dir(args)
    rows = record_behaviour(run.config, genome, threads=args.threads)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / f"behaviour_{label}.csv"
    write_behaviour_csv(csv_path, rows)
    doc = run.config.to_dict()
    score_from_s = float(doc["physics"]["control_dt_s"]) * int(doc["trials"]["score_from_step"])
    held = sum(bool(r["held"]) for r in rows)
    written = plot_behaviour(
        rows,
        out,
        f"behaviour_{label}",
        title=f"{Path(args.run_dir).name} {label}: behaviour in {len(rows)} trials ({held} held)",
        score_from_s=score_from_s,
    )
    print(format_behaviour(rows))
    print(format_behaviour_summary(rows))
    for path in [csv_path, *written]:
        print(f"wrote {path}")
    return 0


def _report_arguments(parser: argparse.ArgumentParser) -> None:
    add_run_dir(parser, "an evolve --out directory")
    parser.add_argument(
        "--out", type=nonempty, metavar="FILE", help="the HTML file (default: RUN_DIR/report.html)"
    )
    parser.add_argument(
        "--replication",
        type=int_at_least(0),
        metavar="K",
        help="the champion's replication (default: the one with the best F)",
    )
    add_trial_option(
        parser, "the trial shown in 3-D (default: the champion's held trial with the highest F)"
    )
    add_set_option(
        parser,
        "override one key of the run's config.toml for the re-evaluations (e.g. "
        "trials.grasp_rule=with_hand); repeatable",
    )
    add_threads_option(parser)


def _run_report(args: argparse.Namespace) -> int:
    from prehension_rs.report import run_report, write_report

    if args.out:
        check_out_file(args.out, "--out")
    text = run_report(
        args.run_dir,
        replication=args.replication,
        trial=args.trial,
        threads=args.threads,
        overrides=args.overrides,
    )
    out = Path(args.out) if args.out else Path(args.run_dir) / "report.html"
    print(f"wrote {write_report(out, text)} ({len(text.encode('utf-8')) // 1024} KB)")
    return 0


PLOT = Command(
    "plot",
    help="Figure 5: best and mean fitness per generation of every replication",
    description="Draw best (solid) and mean (dashed) fitness per generation of every "
    "replication of RUN_DIR, and below them the trials held by each generation's best "
    "genome, as fitness.png and fitness.svg.",
    add_arguments=_plot_arguments,
    run=_run_plot,
)

TABLE = Command(
    "table",
    help="the replications of a run: generations, best F logged and re-evaluated, held",
    description="Print a Markdown table with one row per replication of RUN_DIR: "
    "generations done, best F as logged and as re-evaluated now from the best genome's "
    "genes, the first generation whose best reached F >= 0.9, the trials that genome "
    "holds, the wall time, and whether it succeeds (F >= 0.9 and at least 15 of 18 "
    "held); then how many finished replications succeed. A second table gives, per "
    "replication and object, how that genome behaves in the trials it holds against the paper's "
    "three phases: how many reaches arrive decelerated and the medians of the peak hand "
    "speed, the hand speed while the fingers close, the lift's rotation and the hold.",
    add_arguments=_table_arguments,
    run=_run_table,
)

REPLAY = Command(
    "replay",
    help="Figure 6: a best genome's trials as a table, and one trial replayed (series, "
    "snapshots, GIF, glTF)",
    description="Print a table of every trial of the best genome of the last generation "
    "(object, posture, first grasp step, grasp steps, longest run, held, lift, the "
    "trial's own F on a 0..1 scale, its share of F, strategy), then record one trial "
    "(--trial: an index, best, worst or first-failed) and write "
    "replay_rKK_tII_series.png (joint angles, hand-object distance, hand speed, finger "
    "flexion, touch, grasp), _snapshots.png (five superimposed 3-D snapshots), .gif "
    "(an animation) and .glb (the trial as an animated glTF 2.0 scene of the arm, hand, "
    "object and table, one keyframe per control step, for Blender, three.js or any glTF "
    "viewer). A scene.test_object in the run's config or in --set replaces the sphere "
    "and cylinder, as in the simulation.",
    add_arguments=_replay_arguments,
    run=_run_replay,
)

BEHAVIOUR = Command(
    "behaviour",
    help="the behaviour of a best genome in every trial, measured against the paper's "
    "three phases (reach, close, lift)",
    description="Record every trial of the best genome of the last generation and measure "
    "from the traces (numpy over Evaluator.record, see prehension_rs.behaviour): the "
    "reach (peak hand speed and its time, the speed at the first hand-object and "
    "hand-table contacts as a fraction of the peak, its duration), the arm's stillness "
    "while the fingers close, the rotation of the seven arm joints around the lift "
    "onset, the object's highest point, the hold (hand on the table, the object's "
    "clearance above the table and the hand, the palm's orientation, the parts that touch "
    "the object, thumb opposition) and a strategy class. Writes behaviour_rKK.csv (one "
    "row per trial) and behaviour_rKK.png and .svg (the hand speed profiles with the "
    "three phases beside the other measures), and prints one line per trial and a "
    "summary of the held trials (range and median of each measure), over all of them "
    "and, when more than one object is held, over each object's.",
    add_arguments=_behaviour_arguments,
    run=_run_behaviour,
)

REPORT = Command(
    "report",
    help="one self-contained HTML report of a run (tables, figures, a 3-D trial viewer)",
    description="Write one HTML file that needs no network: the table per replication "
    "(as the table command prints it), Figure 5 with the held trials of each "
    "generation's best, the champion's per-trial table, an interactive 3-D view of one "
    "of its trials (play, pause, scrub, drag to rotate), the config's differences from "
    "its nearest preset, and provenance (version, commit, command line, wall time, "
    "machine).",
    add_arguments=_report_arguments,
    run=_run_report,
)
