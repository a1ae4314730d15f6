"""The commands about the model and the body rather than a run: ``info``, ``config``,
``figure muscle``, ``bench`` and ``script`` (the scripted ceiling)."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from prehension_rs._files import atomic_write_text, check_out_file, make_dir
from prehension_rs._native import (
    Config,
    ConfigError,
    Evaluator,
    __version__,
    max_genomes,
    model_info,
)
from prehension_rs.cli._command import Command, Subcommands, no_arguments
from prehension_rs.cli._options import (
    ANIMATION_EVERY,
    add_animation_options,
    add_config_options,
    add_progress_option,
    add_threads_option,
    add_trial_option,
    int_at_least,
    int_within,
    nonempty,
    positive_float,
    replay_options,
    resolved_config,
)
from prehension_rs.cli._output import PROG, fail

__all__ = ["BENCH", "CONFIG", "FIGURE", "INFO", "MAX_BENCH_GENOMES", "SCRIPT"]

#: Largest ``bench --genomes``: 1e6 random genomes of 381 genes are 0.76 GB (and ~23 days
#: of evaluation on 2 cores).
MAX_BENCH_GENOMES = 1_000_000


def _info_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print the model as JSON")
    add_config_options(parser)


def _run_info(args: argparse.Namespace) -> int:
    from prehension_rs.model_text import format_model, tidy_floats

    info = model_info(resolved_config(args))
    if args.json:
        print(json.dumps(tidy_floats(info), indent=2, sort_keys=True))
    else:
        print(format_model(info, f"{PROG} {__version__}: arm and hand model"))
    return 0


def _config_arguments(parser: argparse.ArgumentParser) -> None:
    add_config_options(parser)
    parser.add_argument(
        "--doc",
        action="store_true",
        help="print every key with its unit, default, allowed values and meaning instead",
    )
    parser.add_argument(
        "--markdown",
        action="store_true",
        help="print that reference as Markdown (the text of docs/config.md); implies --doc",
    )


def _run_config(args: argparse.Namespace) -> int:
    if args.doc or args.markdown:
        from prehension_rs.config_doc import render_markdown, render_text

        sys.stdout.write(render_markdown() if args.markdown else render_text())
        return 0
    sys.stdout.write(resolved_config(args).to_toml())
    return 0


def _muscle_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out",
        required=True,
        type=nonempty,
        metavar="FILE.png",
        help="image file to write; its suffix is the format (png, svg, pdf, ...; none: .png)",
    )
    parser.add_argument(
        "--t-max",
        type=positive_float,
        default=300.0,
        metavar="T",
        help="T_max of the muscle, a finite number > 0 (default 300)",
    )
    add_config_options(parser)


def _run_muscle(args: argparse.Namespace) -> int:
    from prehension_rs.viz.muscle import image_formats, plot_muscle

    config = None
    if args.preset is not None or args.config is not None or args.overrides:
        config = resolved_config(args)
    out = Path(args.out)
    if out.is_dir():
        return fail(
            f"--out {args.out!r} is a directory; give the image's file name, e.g. "
            f"{str(out / 'muscle.png')!r}"
        )
    if not out.suffix:  # what matplotlib would write, said rather than done silently
        out = out.with_name(out.name + ".png")
    check_out_file(out, "--out")
    formats = image_formats()
    if out.suffix[1:].lower() not in formats:
        return fail(
            f"--out {args.out!r}: matplotlib cannot write {out.suffix!r} images; "
            f"allowed: {', '.join('.' + f for f in formats)}"
        )
    print(f"wrote {plot_muscle(out, args.t_max, config)}")
    return 0


def _run_figure_missing(args: argparse.Namespace) -> int:
    return fail(f"figure needs a name: muscle; see {PROG} figure --help")


def _bench_arguments(parser: argparse.ArgumentParser) -> None:
    add_threads_option(parser)
    parser.add_argument(
        "--genomes",
        type=int_within(1, MAX_BENCH_GENOMES),
        metavar="K",
        help=f"random genomes per repeat, at most {MAX_BENCH_GENOMES} (default: 2 per thread)",
    )
    parser.add_argument(
        "--repeats", type=int_at_least(1), default=1, metavar="R", help="timed repeats (default 1)"
    )
    parser.add_argument("--seed", type=int_at_least(0), default=0, help="seed of the genomes")
    parser.add_argument("--json", action="store_true", help="print the measurements as JSON")
    add_config_options(parser)


def _run_bench(args: argparse.Namespace) -> int:
    from prehension_rs.throughput import format_throughput, measure_throughput

    resolved = resolved_config(args)
    trials = resolved.get("trials")
    evaluator = Evaluator(resolved, args.threads)
    genomes = args.genomes or max(2, 2 * evaluator.threads)
    if genomes > max_genomes(evaluator.n_params):
        raise ConfigError(
            f"--genomes {genomes}: genomes x {evaluator.n_params} genes x 8 bytes must be at "
            f"most 2 GiB: at most {max_genomes(evaluator.n_params)} with this network"
        )
    result = measure_throughput(evaluator, genomes, args.repeats, args.seed)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(format_throughput(result, evaluator.n_trials, trials["steps"]))
    return 0


def _script_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--csv", type=nonempty, metavar="FILE.csv", help="also write the table as CSV"
    )
    add_trial_option(
        parser,
        "also write trial I's replay files (as `replay` does: series, snapshots, GIF, "
        "glTF) as script_tII_* in --out",
        dest="replay",
    )
    # The first spelling, kept working (docs/results.md uses it).
    parser.add_argument("--replay", dest="replay", type=int_at_least(0), help=argparse.SUPPRESS)
    parser.add_argument(
        "--out",
        type=nonempty,
        metavar="DIR",
        help="with --trial: directory of the replay files (default: .)",
    )
    add_animation_options(parser, given=True)
    add_progress_option(parser)
    add_config_options(parser)


def _run_script(args: argparse.Namespace) -> int:
    from prehension_rs._native import run_ceiling

    if args.replay is None:  # the replay's options, given without a replay to shape
        for option, given in (
            ("--out", args.out is not None),
            ("--every", args.every is not None),
            ("--no-gif", args.no_gif),
        ):
            if given:
                return fail(f"{option} is only used with --trial I (the replay it writes)")
    args.out = "." if args.out is None else args.out
    args.every = ANIMATION_EVERY if args.every is None else args.every
    if args.csv is not None and Path(args.csv).suffix.lower() != ".csv":
        return fail(f"--csv {args.csv!r}: the file name must end in .csv")
    if args.csv is not None:
        check_out_file(args.csv, "--csv")
    from prehension_rs.ceiling import ceiling_csv, ceiling_rows, format_ceiling

    resolved = resolved_config(args)
    doc = resolved.to_dict()
    out = run_ceiling(resolved)
    rows = ceiling_rows(out, doc)
    print(format_ceiling(rows, out))
    if args.replay is not None:
        code = _write_script_replay(args, resolved, doc, out, rows)
        if code:
            return code
    if args.csv is not None:
        atomic_write_text(Path(args.csv), ceiling_csv(rows))
        print(f"wrote {args.csv}")
    return 0


def _write_script_replay(
    args: argparse.Namespace,
    resolved: Config,
    doc: dict[str, Any],
    out: Mapping[str, Any],
    rows: list[list[Any]],
) -> int:
    """``script --trial I``: trial I recorded and its replay files written."""
    from prehension_rs._native import record_ceiling
    from prehension_rs.replay_files import trial_score_text, write_replay_files

    n = len(rows)
    if args.replay >= n:
        return fail(f"--trial {args.replay} is out of range: the config has trials 0..{n - 1}")
    record = record_ceiling(resolved, args.replay)
    r = rows[args.replay]
    score = trial_score_text(float(out["fitness"][args.replay]), n)
    title = (
        f"scripted ceiling, trial {args.replay} ({r[1]}): {score}; "
        f"grasp {r[3]} steps, longest run {r[4]}, held {'yes' if r[5] else 'no'}"
    )
    out_dir = make_dir(Path(args.out))
    stem = out_dir / f"script_t{args.replay:02d}"
    for path in write_replay_files(record, stem, title, doc, r[1], **replay_options(args)):
        print(f"wrote {path}")
    return 0


INFO = Command(
    "info",
    help="print the model: DOFs, segment masses, sensors, motors, parameters",
    description="Print every DOF with its range, every segment's mass and the counts.",
    add_arguments=_info_arguments,
    run=_run_info,
)

CONFIG = Command(
    "config",
    help="print the resolved config (every key with its value)",
    description="Merge the preset, --config and --set, validate, and print the complete "
    "TOML that a run would save as config.toml.",
    add_arguments=_config_arguments,
    run=_run_config,
)

FIGURE = Command(
    "figure",
    help="draw a figure of the paper",
    description="Draw a figure of the paper.",
    add_arguments=no_arguments,
    run=_run_figure_missing,
    subcommands=Subcommands(
        "figure",
        "FIGURE",
        "which figure",
        (
            Command(
                "muscle",
                help="Figure 2: muscle force against length for several activations",
                description="Figure 2 of the paper: Hill muscle force (eq. 1) against length "
                "1.3..3.7 for several activations, T_max = 300, at zero velocity.",
                add_arguments=_muscle_arguments,
                run=_run_muscle,
            ),
        ),
    ),
)

BENCH = Command(
    "bench",
    help="measure control steps/s and evaluations/s on random genomes",
    description="Evaluate random genomes and report throughput (it is measured, never asserted).",
    add_arguments=_bench_arguments,
    run=_run_bench,
)

SCRIPT = Command(
    "script",
    help="the body's ceiling: a scripted controller on the protocol's trials",
    description="Run the scripted reach-grasp-lift controller of the ceiling table "
    "(hand closing from t = 0 at the servo's speed, PD arm, 4-s trials scored from step "
    "200) on every trial of the config and print, per trial, the first grasp step, the "
    "grasp steps, the longest grasp run, whether the object was held, and eq. 3's F.",
    add_arguments=_script_arguments,
    run=_run_script,
)
