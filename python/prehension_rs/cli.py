"""The ``prehension-rs`` command: ``info``, ``figure muscle``, ``bench``, ``evolve``, and the
analysis of a run: ``plot``, ``replay``, ``test positions`` and ``test objects``.

Every error a user can cause (bad option, bad config, unusable output directory) ends with
one line ``prehension-rs: error: ...`` on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, Optional

import numpy as np

from prehension_rs._files import atomic_write_figure, atomic_write_text, make_dir
from prehension_rs._native import (
    HELD_MIN_RUN_STEPS,
    Config,
    ConfigError,
    Evaluator,
    PrehensionError,
    __version__,
    hill_muscle_force,
    max_genomes,
    model_info,
)
from prehension_rs.config import PRESETS, load_config, merge_layers
from prehension_rs.errors import RunDirError

if TYPE_CHECKING:
    from prehension_rs.analysis import RunData

__all__ = ["build_parser", "main"]

PROG = "prehension-rs"

_THREADS_HELP = "worker threads, at most 4 per CPU and 1024 (default: all cores)"


class _UsageError(Exception):
    """Raised instead of argparse's print-usage-and-exit."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise _UsageError(message)


def _int_at_least(lowest: int) -> Any:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < lowest:
            raise argparse.ArgumentTypeError(f"must be >= {lowest}, got {value}")
        return value

    parse.__name__ = "integer"
    return parse


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


_positive_float.__name__ = "number"


def _nonempty(text: str) -> str:
    # Path("") is the current directory: an empty --out would write there.
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a path, got an empty string")
    return text


_nonempty.__name__ = "path"


def _int_within(lowest: int, highest: int) -> Any:
    def parse(text: str) -> int:
        value: int = _int_at_least(lowest)(text)
        if value > highest:
            raise argparse.ArgumentTypeError(f"must be <= {highest}, got {value}")
        return value

    parse.__name__ = "integer"
    return parse


#: Largest ``bench --genomes``: 1e6 random genomes of 381 genes are 0.76 GB (and ~23 days
#: of evaluation on 2 cores).
MAX_BENCH_GENOMES = 1_000_000


def _one_of(*names: str) -> Any:
    def parse(text: str) -> str:
        if text not in names:
            raise argparse.ArgumentTypeError(f"expected {' or '.join(names)}, got {text!r}")
        return text

    parse.__name__ = "name"
    return parse


def _add_config_options(
    parser: argparse.ArgumentParser, *, preset: bool = True, resume: bool = False
) -> None:
    """The config group of every command that builds a config: ``--preset``, ``--config``
    and ``--set``, applied in that order. ``preset=False`` is kept for callers that
    predate --preset on every command; ``resume`` adds evolve's note."""
    if preset:
        parser.add_argument(
            "--preset",
            default=None,
            metavar="NAME",
            help=f"base config: {' or '.join(PRESETS)} (default: paper, the paper's budget: "
            "100 genomes, 400 generations, 10 replications; quick: a smoke run of a few "
            "minutes, which rarely evolves a hold)"
            + ("; on --resume, the run's saved config" if resume else ""),
        )
    parser.add_argument(
        "--config",
        type=_nonempty,
        metavar="FILE",
        help="TOML config merged over the preset (keys as printed by `prehension-rs config`)",
    )
    _add_set_option(
        parser,
        "override one key; VALUE is a TOML literal (3, 0.5, true, [1, 2]) or else a string; "
        "repeatable",
    )


def _add_animation_options(parser: argparse.ArgumentParser, *, every: int = 4) -> None:
    """The GIF group: ``--every`` and ``--no-gif``."""
    parser.add_argument(
        "--every",
        type=_int_at_least(1),
        default=every,
        metavar="N",
        help=f"animate every N-th control step (default {every})",
    )
    parser.add_argument(
        "--no-gif", action="store_true", help="skip the GIF animation (the .glb is written)"
    )


def _add_threads_option(parser: argparse.ArgumentParser, extra: str = "") -> None:
    """``--threads N``, the same on every command (``extra`` adds to its help)."""
    parser.add_argument("--threads", type=_int_at_least(1), metavar="N", help=_THREADS_HELP + extra)


def _add_progress_option(parser: argparse.ArgumentParser) -> None:
    """``--no-progress``, the same on every command that draws a progress bar."""
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress bars (for logs and CI)"
    )


def _add_replication_option(parser: argparse.ArgumentParser, *, several: bool = False) -> None:
    """``--replication K``: which replication of RUN_DIR (default: the best one, whose last
    best genome has the highest F); with ``several``, one or more (default: all). The
    plural ``--replications`` is evolve's count; on the test commands it stays a hidden
    alias of ``--replication``."""
    if several:
        parser.add_argument(
            "--replication",
            dest="replications",
            type=_int_at_least(0),
            nargs="+",
            metavar="K",
            help="replications to test, one or more (default: all)",
        )
        parser.add_argument(
            "--replications",
            dest="replications",
            type=_int_at_least(0),
            nargs="+",
            help=argparse.SUPPRESS,
        )
        return
    parser.add_argument(
        "--replication",
        type=_int_at_least(0),
        metavar="K",
        help="replication whose last best genome to use (default: the best replication, "
        "whose last best F is highest)",
    )


def _add_set_option(parser: argparse.ArgumentParser, text: str) -> None:
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help=text,
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the command (exposed for documentation and tests)."""
    parser = _Parser(
        prog=PROG,
        description="Evolution of prehension in an anthropomorphic neurorobotic arm "
        "(Massera, Cangelosi & Nolfi 2007), Rust physics with a Python front.",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", help="what to do")

    info = commands.add_parser(
        "info",
        help="print the model: DOFs, segment masses, sensors, motors, parameters",
        description="Print every DOF with its range, every segment's mass and the counts.",
    )
    info.add_argument("--json", action="store_true", help="print the model as JSON")
    _add_config_options(info)
    info.set_defaults(func=_cmd_info)

    config = commands.add_parser(
        "config",
        help="print the resolved config (every key with its value)",
        description="Merge the preset, --config and --set, validate, and print the complete "
        "TOML that a run would save as config.toml.",
    )
    _add_config_options(config)
    config.add_argument(
        "--doc",
        action="store_true",
        help="print every key with its unit, default, allowed values and meaning instead",
    )
    config.add_argument(
        "--markdown",
        action="store_true",
        help="print that reference as Markdown (the text of docs/config.md); implies --doc",
    )
    config.set_defaults(func=_cmd_config)

    figure = commands.add_parser(
        "figure", help="draw a figure of the paper", description="Draw a figure of the paper."
    )
    figures = figure.add_subparsers(dest="figure", metavar="FIGURE", help="which figure")
    muscle = figures.add_parser(
        "muscle",
        help="Figure 2: muscle force against length for several activations",
        description="Figure 2 of the paper: Hill muscle force (eq. 1) against length "
        "1.3..3.7 for several activations, T_max = 300, at zero velocity.",
    )
    muscle.add_argument(
        "--out",
        required=True,
        type=_nonempty,
        metavar="FILE.png",
        help="image file to write; its suffix is the format (png, svg, pdf, ...; none: .png)",
    )
    muscle.add_argument(
        "--t-max",
        type=_positive_float,
        default=300.0,
        metavar="T",
        help="T_max of the muscle, a finite number > 0 (default 300)",
    )
    _add_config_options(muscle)
    muscle.set_defaults(func=_cmd_figure_muscle)
    figure.set_defaults(func=_cmd_figure_missing)

    bench = commands.add_parser(
        "bench",
        help="measure control steps/s and evaluations/s on random genomes",
        description="Evaluate random genomes and report throughput (it is measured, "
        "never asserted).",
    )
    _add_threads_option(bench)
    bench.add_argument(
        "--genomes",
        type=_int_within(1, MAX_BENCH_GENOMES),
        metavar="K",
        help=f"random genomes per repeat, at most {MAX_BENCH_GENOMES} (default: 2 per thread)",
    )
    bench.add_argument(
        "--repeats", type=_int_at_least(1), default=1, metavar="R", help="timed repeats (default 1)"
    )
    bench.add_argument("--seed", type=_int_at_least(0), default=0, help="seed of the genomes")
    bench.add_argument("--json", action="store_true", help="print the measurements as JSON")
    _add_config_options(bench)
    bench.set_defaults(func=_cmd_bench)

    script = commands.add_parser(
        "script",
        help="the body's ceiling: a scripted controller on the protocol's trials",
        description="Run the scripted reach-grasp-lift controller of the ceiling table "
        "(hand closing from t = 0 at the servo's speed, PD arm, 4-s trials scored from step "
        "200) on every trial of the config and print, per trial, the first grasp step, the "
        "grasp steps, the longest grasp run, whether the object was held, and eq. 3's F.",
    )
    script.add_argument(
        "--csv", type=_nonempty, metavar="FILE.csv", help="also write the table as CSV"
    )
    script.add_argument(
        "--trial",
        dest="replay",
        type=_int_at_least(0),
        metavar="I",
        help="also write trial I's replay files (as `replay` does: series, snapshots, GIF, "
        "glTF) as script_tII_* in --out",
    )
    # The first spelling, kept working (docs/results.md uses it).
    script.add_argument("--replay", dest="replay", type=_int_at_least(0), help=argparse.SUPPRESS)
    script.add_argument(
        "--out",
        type=_nonempty,
        default=".",
        metavar="DIR",
        help="directory of the replay files (default: .)",
    )
    _add_animation_options(script)
    _add_progress_option(script)
    _add_config_options(script)
    script.set_defaults(func=_cmd_script)

    study = commands.add_parser(
        "study",
        help="controlled runs: one evolution per condition of a study file, several seeds each",
        description="Run (or resume) every condition of STUDY.toml as an evolve run in "
        "OUT/<condition>, with the same seeds, then evaluate each replication's last best "
        "genome again from its genes under the study's measure overlay and write "
        "OUT/study.csv, OUT/study.md (one line per condition) and OUT/study.png. Ctrl-C stops "
        "at a generation boundary; running the same command again continues. See "
        "docs/science.md for the file's format and docs/study/ for the studies run here.",
    )
    study.add_argument("study_file", type=_nonempty, metavar="STUDY.toml", help="the study file")
    study.add_argument(
        "--out", required=True, type=_nonempty, metavar="DIR", help="directory of the runs"
    )
    _add_threads_option(study)
    _add_progress_option(study)
    study.set_defaults(func=_cmd_study)

    evolve = commands.add_parser(
        "evolve",
        help="run the paper's evolution (resumable)",
        description="Run the paper's truncation GA (each generation the evolution.parents best "
        "genomes make evolution.copies_per_parent copies each, the first intact, the others "
        "mutated bit by bit; the paper: 20 x 5) for each replication, "
        "writing history.csv, best genomes, checkpoints and a summary to --out. "
        "Ctrl-C stops at the next generation boundary; --resume continues.",
    )
    _add_config_options(evolve, resume=True)
    evolve.add_argument(
        "--out",
        required=True,
        type=_nonempty,
        metavar="DIR",
        help="output directory (one run at a time: a second process on it is refused)",
    )
    evolve.add_argument("--seed", type=_int_at_least(0), help="base seed (evolution.seed)")
    evolve.add_argument(
        "--replications", type=_int_at_least(1), metavar="N", help="evolution.replications"
    )
    evolve.add_argument(
        "--generations", type=_int_at_least(1), metavar="N", help="evolution.generations"
    )
    evolve.add_argument(
        "--threads",
        type=_int_at_least(1),
        metavar="N",
        help=f"{_THREADS_HELP}; with --backend ray, the threads of each actor",
    )
    evolve.add_argument(
        "--resume", action="store_true", help="continue the run saved in --out from its checkpoints"
    )
    evolve.add_argument(
        "--from",
        dest="from_run",
        type=_nonempty,
        metavar="RUN_DIR",
        help="start from the last population of a replication of the run in RUN_DIR instead "
        "of a random one (recorded in --out/origin.json; a resume needs no --from)",
    )
    evolve.add_argument(
        "--from-replication",
        type=_int_at_least(0),
        default=None,
        metavar="K",
        help="with --from: the replication whose population is taken (default 0)",
    )
    evolve.add_argument(
        "--no-progress", action="store_true", help="no progress bars (for logs and CI)"
    )
    evolve.add_argument(
        "--backend",
        type=_one_of("local", "ray"),
        default="local",
        metavar="local|ray",
        help="where genomes are evaluated: this machine's pool (default) or a Ray cluster "
        "(pip install 'prehension-rs[ray]'); results are identical",
    )
    evolve.add_argument(
        "--address",
        metavar="auto|HOST:PORT",
        help="with --backend ray: the cluster's head (default: RAY_ADDRESS or the cluster "
        "started on this machine, else a new local one)",
    )
    evolve.add_argument(
        "--actors",
        type=_int_at_least(1),
        metavar="N",
        help="with --backend ray: number of actors, each with --threads threads "
        "(default: one per node with all its CPUs)",
    )
    evolve.add_argument(
        "--concurrent",
        type=_int_at_least(1),
        default=1,
        metavar="K",
        help="evolve up to K replications in lockstep, their genomes evaluated in one batch "
        "per generation (default 1: one after the other); results are identical",
    )
    evolve.set_defaults(func=_cmd_evolve)

    demo = commands.add_parser(
        "demo",
        help="replay the evolved champion shipped with the package (about 30 s)",
        description="Evaluate the champion that ships with the package (the best genome of "
        "the project's campaign, with the config it evolved under) in every trial, print a "
        "table per trial (object, first grasp step, grasp steps, longest run, held, lift, "
        "the trial's F), and write the replay of one trial to --out: a time-series PNG, "
        "snapshots, an animated GIF, a glTF file and report.html (the report command's "
        "page of the champion: its trials and a 3-D view of the replayed one).",
    )
    demo.add_argument(
        "--out",
        default="demo",
        type=_nonempty,
        metavar="DIR",
        help="where to write the replay files (default: ./demo)",
    )
    demo.add_argument(
        "--trial",
        type=_int_at_least(0),
        metavar="I",
        help="the trial to replay (default: the held trial with the highest F)",
    )
    _add_threads_option(demo)
    _add_animation_options(demo, every=8)
    _add_progress_option(demo)
    demo.set_defaults(func=_cmd_demo)
    _add_analysis_commands(commands)
    _add_report_command(commands)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the command line; returns the exit code (0 ok, 2 bad input, 130 interrupted)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _UsageError as exc:
        return _fail(str(exc))
    except SystemExit as exc:  # --help and --version
        return exc.code if isinstance(exc.code, int) else 0
    args.command_line = shlex.join([PROG, *(sys.argv[1:] if argv is None else argv)])
    if args.command is None:
        return _fail(
            "a command is required (info, config, figure, bench, script, study, evolve, demo, "
            f"report, table, plot, replay, behaviour, test); see {PROG} --help"
        )
    handler = _StderrHandler()
    logger = logging.getLogger("prehension_rs")
    logger.addHandler(handler)
    if logger.level == logging.NOTSET:
        logger.setLevel(logging.INFO)
    stdout = sys.stdout = _GuardedStdout(sys.stdout)
    try:
        code: int = args.func(args)
        stdout.flush()
    except _StdoutError as exc:
        saved = getattr(args, "saved_in", None)
        note = f"; the run's results are saved in {saved}" if saved else ""
        return _fail(f"cannot write to standard output: {exc.strerror or exc}{note}")
    except PrehensionError as exc:
        return _fail(str(exc))
    except OSError as exc:
        where = f" {exc.filename!r}" if exc.filename else ""
        return _fail(f"cannot access{where}: {exc.strerror or exc}")
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    finally:
        sys.stdout = stdout.inner
        logger.removeHandler(handler)
    return code


class _StdoutError(OSError):
    """Standard output cannot be written (a full disk, a closed pipe)."""


class _GuardedStdout:
    """``sys.stdout`` during a command: a failed write or flush is a :class:`_StdoutError`,
    told apart from the files a command reads and writes. After one, what is still buffered
    goes to the null device, so that Python's own flush at exit does not fail again."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner

    def write(self, text: str) -> int:
        try:
            return int(self.inner.write(text))
        except OSError as exc:
            raise self._failed(exc) from None

    def flush(self) -> None:
        try:
            self.inner.flush()
        except OSError as exc:
            raise self._failed(exc) from None

    def _failed(self, exc: OSError) -> _StdoutError:
        if self.inner is sys.__stdout__:
            try:
                null = os.open(os.devnull, os.O_WRONLY)
                os.dup2(null, self.inner.fileno())
                os.close(null)
            except (OSError, ValueError):
                pass
        return _StdoutError(exc.errno, exc.strerror)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


class _StderrHandler(logging.Handler):
    """The package's log lines on the ``sys.stderr`` of the moment, as ``prehension-rs: ...``."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.setFormatter(logging.Formatter(f"{PROG}: %(message)s"))

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stderr.write(self.format(record) + "\n")
            sys.stderr.flush()
        except (OSError, ValueError):
            pass


def _path(value: Optional[str]) -> Optional[Path]:
    # A --config value is a file name; a plain str would be read as TOML text.
    return None if value is None else Path(value)


def _fail(message: str) -> int:
    line = " ".join(message.split())
    print(f"{PROG}: error: {line}", file=sys.stderr)
    return 2


# --- commands -----------------------------------------------------------------------------


def _cmd_config(args: argparse.Namespace) -> int:
    if args.doc or args.markdown:
        from prehension_rs.config_doc import render_markdown, render_text

        sys.stdout.write(render_markdown() if args.markdown else render_text())
        return 0
    sys.stdout.write(
        load_config(args.preset or "paper", _path(args.config), args.overrides).to_toml()
    )
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    info = model_info(load_config(args.preset or "paper", _path(args.config), args.overrides))
    if args.json:
        print(json.dumps(_tidy_floats(info), indent=2, sort_keys=True))
        return 0
    dofs = info.get("dofs", [])
    segments = info.get("segments", [])
    lines = [f"{PROG} {__version__}: arm and hand model", "", f"DOFs ({len(dofs)}):"]
    width = max((len(str(d.get("name", ""))) for d in dofs), default=4)
    lines.append(f"  {'name':<{width}}  {'kind':<10} {'lo_deg':>8} {'hi_deg':>8}")
    for d in dofs:
        lo, hi = float(d.get("lo_deg", "nan")), float(d.get("hi_deg", "nan"))
        lines.append(
            f"  {d.get('name', '?'):<{width}}  {d.get('kind', '')!s:<10} {lo:8.1f} {hi:8.1f}"
        )
    width = max((len(str(s.get("name", ""))) for s in segments), default=4)
    lines += ["", f"Segments ({len(segments)}):", f"  {'name':<{width}}  {'mass_g':>9}"]
    for s in segments:
        lines.append(
            f"  {s.get('name', '?'):<{width}}  {1000.0 * float(s.get('mass_kg', 0.0)):9.3f}"
        )
    lines += [
        "",
        f"total mass: {1000.0 * float(info.get('total_mass_kg', 0.0)):.2f} g",
        f"sensors: {info.get('n_sensors')}  motors: {info.get('n_motors')}  "
        f"parameters: {info.get('n_params')}  trials: {info.get('n_trials')}",
    ]
    print("\n".join(lines))
    return 0


def _tidy_floats(value: Any) -> Any:
    """``value`` with every float rounded to 12 significant digits (still a number), so
    that a degree converted from radians prints as 60.0, not 59.99999999999999."""
    if isinstance(value, float):
        return float(f"{value:.12g}") if math.isfinite(value) else value
    if isinstance(value, dict):
        return {k: _tidy_floats(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_tidy_floats(v) for v in value]
    return value


def _cmd_figure_missing(args: argparse.Namespace) -> int:
    return _fail(f"figure needs a name: muscle; see {PROG} figure --help")


def _cmd_figure_muscle(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    config = None
    if args.preset is not None or args.config is not None or args.overrides:
        config = load_config(args.preset or "paper", _path(args.config), args.overrides)
    out = Path(args.out)
    if out.is_dir():
        return _fail(
            f"--out {args.out!r} is a directory; give the image's file name, e.g. "
            f"{str(out / 'muscle.png')!r}"
        )
    if not out.suffix:  # what matplotlib would write, said rather than done silently
        out = out.with_name(out.name + ".png")
    formats = plt.figure().canvas.get_supported_filetypes()
    plt.close("all")
    if out.suffix[1:].lower() not in formats:
        return _fail(
            f"--out {args.out!r}: matplotlib cannot write {out.suffix!r} images; "
            f"allowed: {', '.join('.' + f for f in sorted(formats))}"
        )
    lengths = np.linspace(1.3, 3.7, 241)
    activations = (0.0, 0.25, 0.5, 0.75, 1.0)
    fig, ax = plt.subplots(figsize=(7.6, 4.4), dpi=150)
    for a in activations:
        force = hill_muscle_force(a, lengths, 0.0, args.t_max, config)
        ax.plot(lengths, force, label=f"{a:g}" + (" (passive)" if a == 0 else ""))
    ax.axvline(2.5, color="0.6", linestyle=":", linewidth=1)
    ax.annotate(
        r"rest length $R_L$",
        (2.5, 0),
        xytext=(4, 6),
        textcoords="offset points",
        fontsize=8,
        color="0.4",
    )
    ax.set_xlim(1.3, 3.7)
    ax.set_xlabel("muscle length x (1.3 = shortest, 3.7 = longest)")
    ax.set_ylabel(r"force $T = T_A + T_P$ (N)")
    ax.set_title(rf"Hill muscle force (eq. 1), $T_{{max}}$ = {args.t_max:g}, zero velocity")
    ax.grid(True, alpha=0.3)
    ax.legend(title="activation a", fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    atomic_write_figure(fig, out)
    plt.close(fig)
    print(f"wrote {out}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    resolved = load_config(args.preset or "paper", _path(args.config), args.overrides)
    trials = resolved.get("trials")
    evaluator = Evaluator(resolved, args.threads)
    genomes = args.genomes or max(2, 2 * evaluator.threads)
    if genomes > max_genomes(evaluator.n_params):
        raise ConfigError(
            f"--genomes {genomes}: genomes x {evaluator.n_params} genes x 8 bytes must be at "
            f"most 2 GiB: at most {max_genomes(evaluator.n_params)} with this network"
        )
    rng = np.random.default_rng(args.seed)
    genes = rng.integers(0, 1 << 16, size=(genomes, evaluator.n_params), dtype=np.uint16)
    # Timed in Rust around the evaluation itself, without Python's overhead.
    measured = evaluator.bench(genes, args.repeats)
    seconds = max(float(measured["seconds"]), 1e-9)
    control_steps = int(measured["control_steps"])
    evaluations = genomes * args.repeats
    result = {
        "threads": evaluator.threads,
        "genomes": genomes,
        "repeats": args.repeats,
        "evaluations": evaluations,
        "control_steps": control_steps,
        "seconds": seconds,
        "evaluations_per_s": evaluations / seconds,
        "control_steps_per_s": control_steps / seconds,
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(
            f"threads {result['threads']}, {evaluations} evaluations "
            f"({evaluator.n_trials} trials x {trials['steps']} steps) in {seconds:.2f} s\n"
            f"control steps/s: {result['control_steps_per_s']:.0f}\n"
            f"evaluations/s:   {result['evaluations_per_s']:.3f}"
        )
    return 0


def _cmd_script(args: argparse.Namespace) -> int:
    from prehension_rs._native import run_ceiling

    if args.csv is not None and Path(args.csv).suffix.lower() != ".csv":
        return _fail(f"--csv {args.csv!r}: the file name must end in .csv")
    from prehension_rs.analysis import trial_kind

    resolved = load_config(args.preset or "paper", _path(args.config), args.overrides)
    doc = resolved.to_dict()
    out = run_ceiling(resolved)
    n = len(out["fitness"])
    header = [
        "trial",
        "object",
        "first_grasp_step",
        "grasp_steps",
        "longest_grasp_run",
        "held",
        "trial_f",
        "f_share",
    ]
    rows = []
    for i in range(n):
        first = int(out["first_grasp_step"][i])
        share = float(out["fitness"][i])
        rows.append(
            [
                i,
                trial_kind(doc, i),
                first if first >= 0 else "",
                int(out["grasp_steps"][i]),
                int(out["longest_grasp_run"][i]),
                bool(out["held"][i]),
                share * n,
                share,
            ]
        )
    print(
        f"{'trial':>5} {'object':>9} {'first':>6} {'grasp':>6} {'run':>5} {'held':>5} "
        f"{'F of trial (0..1)':>17} {'share of F':>10}"
    )
    for r in rows:
        held_text = "yes" if r[5] else "no"
        print(
            f"{r[0]:>5} {r[1]:>9} {r[2]!s:>6} {r[3]:>6} {r[4]:>5} {held_text:>5} {r[6]:>17.4f} "
            f"{r[7]:>10.5f}"
        )
    total = float(np.sum(out["fitness"]))
    held = int(np.sum(out["held"]))
    print(f"F = {total:.4f} over {n} trials; held in {held}/{n}")
    if args.replay is not None:
        from prehension_rs._native import record_ceiling

        if args.replay >= n:
            return _fail(f"--trial {args.replay} is out of range: the config has trials 0..{n - 1}")
        record = record_ceiling(resolved, args.replay)
        r = rows[args.replay]
        score = _trial_score_text(float(out["fitness"][args.replay]), n)
        title = (
            f"scripted ceiling, trial {args.replay} ({r[1]}): {score}; "
            f"grasp {r[3]} steps, longest run {r[4]}, held {'yes' if r[5] else 'no'}"
        )
        out_dir = make_dir(Path(args.out))
        stem = out_dir / f"script_t{args.replay:02d}"
        for path in _write_replay(args, record, stem, title, doc, trial_kind(doc, args.replay)):
            print(f"wrote {path}")
    if args.csv is not None:
        import csv
        import io

        table = io.StringIO(newline="")
        writer = csv.writer(table)
        writer.writerow(header)
        writer.writerows(rows)
        atomic_write_text(Path(args.csv), table.getvalue())
        print(f"wrote {args.csv}")
    return 0


def _cmd_evolve(args: argparse.Namespace) -> int:
    from prehension_rs.evolve import describe_result, evolve

    if args.from_replication is not None and args.from_run is None:
        raise ConfigError("--from-replication is only used with --from RUN_DIR")
    # A resume applies only what is given over the run's saved config.
    preset = args.preset if args.resume else (args.preset or "paper")
    doc = merge_layers(preset, _path(args.config), args.overrides)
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
        _print_next_commands(args.out, int(best["replication"]), args.threads)
    if summary.get("complete"):
        from prehension_rs.report import run_report, write_report_quietly

        written = write_report_quietly(
            args.out,
            lambda: run_report(args.out, threads=args.threads, command=args.command_line),
        )
        if written is not None:
            print(f"wrote {written}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from prehension_rs.analysis import trial_kind, trial_objects
    from prehension_rs.demo import champion, format_table, trial_table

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
        return _fail(f"--trial {args.trial} is out of range: the champion has trials 0..{n - 1}")
    else:
        trial = args.trial
    record = Evaluator(best.config, args.threads).record(best.genome, trial)
    doc = Config(best.config).to_dict()
    obj = trial_objects(best.config)[trial]["name"]
    title = (
        f"champion, trial {trial} ({obj}), trial F {n * float(record['outcome']['fitness']):.3f}"
        f" of 1; {_hold_text(record['outcome'])}"
    )
    out = Path(args.out)
    make_dir(out)
    stem = out / f"champion_t{trial:02d}"
    for path in _write_replay(args, record, stem, title, doc, trial_kind(doc, trial)):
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


def _cmd_study(args: argparse.Namespace) -> int:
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


# --- analysis of a run (plot, replay, test) ---------------------------------------------------


def _add_run_options(
    parser: argparse.ArgumentParser, *, threads: bool = True, replications: bool = False
) -> None:
    parser.add_argument(
        "run_dir", type=_nonempty, metavar="RUN_DIR", help="a run directory made by evolve"
    )
    parser.add_argument(
        "--out",
        type=_nonempty,
        metavar="DIR",
        help="where to write the files (default: RUN_DIR/figs)",
    )
    _add_set_option(
        parser,
        "override one key of the run's config.toml (e.g. sensors.touch=false); repeatable",
    )
    if replications:
        _add_replication_option(parser, several=True)
    if threads:
        _add_threads_option(parser)
        _add_progress_option(parser)


def _add_analysis_commands(commands: Any) -> None:
    plot = commands.add_parser(
        "plot",
        help="Figure 5: best and mean fitness per generation of every replication",
        description="Draw best (solid) and mean (dashed) fitness per generation of every "
        "replication of RUN_DIR, and below them the trials held by each generation's best "
        "genome, as fitness.png and fitness.svg.",
    )
    _add_run_options(plot, threads=False)
    plot.set_defaults(func=_cmd_plot)

    table = commands.add_parser(
        "table",
        help="the replications of a run: generations, best F logged and re-evaluated, held",
        description="Print a Markdown table with one row per replication of RUN_DIR: "
        "generations done, best F as logged and as re-evaluated now from the best genome's "
        "genes, the first generation whose best reached F >= 0.9, the trials that genome "
        "holds, the wall time, and whether it succeeds (F >= 0.9 and at least 15 of 18 "
        "held); then how many finished replications succeed.",
    )
    table.add_argument(
        "run_dir", type=_nonempty, metavar="RUN_DIR", help="a run directory made by evolve"
    )
    _add_set_option(
        table,
        "override one key of the run's config.toml for the re-evaluation (e.g. "
        "trials.grasp_rule=with_hand); repeatable",
    )
    _add_threads_option(table)
    table.set_defaults(func=_cmd_table)

    replay = commands.add_parser(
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
    )
    _add_run_options(replay)
    _add_replication_option(replay)
    replay.add_argument(
        "--trial",
        type=_trial_choice,
        default="best",
        metavar="I|best|worst|first-failed",
        help="the trial to replay: its index, or best (the held trial with the highest F of "
        "trial, else the highest), worst (the lowest among those not held, else among all) "
        "or first-failed (the first trial not held; exit 2 if every trial held) "
        "(default: best)",
    )
    replay.add_argument(
        "--genome",
        type=_nonempty,
        metavar="FILE.npy",
        help="replay this genome instead ((n_params,) uint16, or the last row of a 2-D array)",
    )
    _add_animation_options(replay)
    replay.set_defaults(func=_cmd_replay)

    behaviour = commands.add_parser(
        "behaviour",
        help="the behaviour of a best genome in every trial, measured against the paper's "
        "three phases (reach, close, lift)",
        description="Record every trial of the best genome of the last generation and measure "
        "from the traces (numpy over Evaluator.record, see prehension_rs.behaviour): the "
        "reach (peak hand speed and its time, the speed at the first hand-object and "
        "hand-table contacts as a fraction of the peak, its duration), the arm's stillness "
        "while the fingers close, the forearm and wrist rotation of the lift, the hold "
        "(hand on the table, the object's clearance above the table and the hand, the palm's "
        "orientation, the parts that touch the object, thumb opposition) and a strategy "
        "class. Writes behaviour_rKK.csv (one row per trial) and behaviour_rKK.png and .svg "
        "(the hand speed profiles with the three phases beside the other measures), and "
        "prints one line per trial.",
    )
    _add_run_options(behaviour, threads=False)
    _add_replication_option(behaviour)
    behaviour.add_argument(
        "--genome",
        type=_nonempty,
        metavar="FILE.npy",
        help="measure this genome instead ((n_params,) uint16, or the last row of a 2-D "
        "array); the files are then named after it",
    )
    _add_threads_option(behaviour)
    behaviour.set_defaults(func=_cmd_behaviour)

    test = commands.add_parser(
        "test",
        help="test best genomes on conditions they did not evolve in",
        description="Generalisation tests of the best genomes: other object positions "
        "(Figure 7 of the paper) and other objects (Figures 8-9).",
    )
    tests = test.add_subparsers(dest="test", metavar="TEST", help="which test")
    positions = tests.add_parser(
        "positions",
        help="Figure 7: object positions on a grid x objects x the config's trials",
        description="Evaluate the best genome of each replication with the object at every "
        "point of the [analysis] grid (position_grid, position_x_m, position_y_m) x every "
        "object x the config's trials; writes positions_rep_KK.csv (one row per condition) "
        "and positions_rep_KK.png and .svg (per object, heat maps of the grasp rate and of the "
        "held rate: "
        f"trials with at least {HELD_MIN_RUN_STEPS} consecutive grasp steps and a grasp at the "
        "last step).",
    )
    _add_run_options(positions, replications=True)
    positions.set_defaults(func=_cmd_test_positions)
    objects = tests.add_parser(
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
    )
    _add_run_options(objects, replications=True)
    objects.set_defaults(func=_cmd_test_objects)
    test.set_defaults(func=_cmd_test_missing)


def _add_report_command(commands: Any) -> None:
    report = commands.add_parser(
        "report",
        help="one self-contained HTML report of a run (tables, figures, a 3-D trial viewer)",
        description="Write one HTML file that needs no network: the table per replication "
        "(as the table command prints it), Figure 5 with the held trials of each "
        "generation's best, the champion's per-trial table, an interactive 3-D view of one "
        "of its trials (play, pause, scrub, drag to rotate), the config's differences from "
        "its nearest preset, and provenance (version, commit, command line, wall time, "
        "machine).",
    )
    report.add_argument(
        "run_dir", type=_nonempty, metavar="RUN_DIR", help="an evolve --out directory"
    )
    report.add_argument(
        "--out", type=_nonempty, metavar="FILE", help="the HTML file (default: RUN_DIR/report.html)"
    )
    report.add_argument(
        "--replication",
        type=_int_at_least(0),
        metavar="K",
        help="the champion's replication (default: the one with the best F)",
    )
    report.add_argument(
        "--trial",
        type=_int_at_least(0),
        metavar="I",
        help="the trial shown in 3-D (default: the champion's held trial with the highest F)",
    )
    _add_set_option(
        report,
        "override one key of the run's config.toml for the re-evaluations (e.g. "
        "trials.grasp_rule=with_hand); repeatable",
    )
    _add_threads_option(report)
    report.set_defaults(func=_cmd_report)


def _cmd_report(args: argparse.Namespace) -> int:
    from prehension_rs.report import run_report, write_report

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


def _figs_dir(args: argparse.Namespace) -> Path:
    return Path(args.out) if args.out else Path(args.run_dir) / "figs"


def _cmd_table(args: argparse.Namespace) -> int:
    from prehension_rs.analysis import open_run
    from prehension_rs.campaign import format_markdown, replication_table

    run = open_run(args.run_dir, args.overrides)
    rows = replication_table(run, args.threads)
    if not rows:
        return _fail(f"{args.run_dir!r} has no replication with a generation yet")
    print(format_markdown(rows))
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from prehension_rs import plots
    from prehension_rs.analysis import open_run

    run = open_run(args.run_dir, args.overrides)
    histories, missing = {}, []
    for rep in run.replications:
        # A live run writes a replication's history.csv after its first generation.
        if not (run.rep_dir(rep) / "history.csv").is_file():
            missing.append(rep)
            continue
        history = run.history(rep)
        if len(history["best"]):
            histories[rep] = history
        else:
            missing.append(rep)
    if not histories:
        return _fail(f"{args.run_dir!r} has no generation in any rep_XX/history.csv")
    written = plots.plot_fitness(
        histories,
        _figs_dir(args),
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


def _cmd_replay(args: argparse.Namespace) -> int:
    from prehension_rs.analysis import best_replication, open_run, replay_trial
    from prehension_rs.trial_choice import format_trial_rows, pick_trial, trial_rows

    run = open_run(args.run_dir, args.overrides)
    if isinstance(args.trial, int) and args.trial >= run.n_trials:
        return _fail(
            f"--trial {args.trial} is out of range: the config has trials 0..{run.n_trials - 1}"
        )
    rep = None
    if args.genome is not None:
        genome, label = run.genome_file(args.genome), Path(args.genome).stem
    else:
        rep = args.replication if args.replication is not None else best_replication(run)
        genome, label = run.best_genome(rep), f"r{rep:02d}"
    rows = trial_rows(run.config, genome, args.threads)
    trial = pick_trial(rows, args.trial)
    if trial is None:
        return _fail(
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
        f"{_trial_score_text(float(outcome['fitness']), run.n_trials)}; {_hold_text(outcome)}"
    )
    stem = _figs_dir(args) / f"replay_{replay.label}_t{trial:02d}"
    for path in _write_replay(args, replay.record, stem, title, replay.config, replay.object_kind):
        print(f"wrote {path}")
    return 0


def _trial_choice(text: str) -> Any:
    from prehension_rs.trial_choice import parse_trial

    try:
        return parse_trial(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


_trial_choice.__name__ = "trial"


def _trial_score_text(share: float, n_trials: int) -> str:
    """A trial's score on its own 0..1 scale (1: grasped in every scored step) and, labelled,
    its share of F (eq. 3 sums the shares of the ``n_trials`` trials)."""
    return f"F of trial {share * n_trials:.3f} of 1 (share of F {share:.4g})"


def _cmd_behaviour(args: argparse.Namespace) -> int:
    from prehension_rs.analysis import best_replication, open_run
    from prehension_rs.behaviour import plot_behaviour, record_behaviour, write_behaviour_csv

    run = open_run(args.run_dir, args.overrides)
    if args.genome is not None:
        genome, label = run.genome_file(args.genome), Path(args.genome).stem
    else:
        rep = args.replication if args.replication is not None else best_replication(run)
        genome, label = run.best_genome(rep), f"r{rep:02d}"
    rows = record_behaviour(run.config, genome, threads=args.threads)
    out = _figs_dir(args)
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
    print(
        f"{'trial':>5} {'object':<8} {'peak m/s':>8} {'at s':>5} {'first':<6} {'arrive':>6} "
        f"{'close m/s':>9} {'arm deg/s':>9} {'twist':>6} {'table':>5} {'clear cm':>8} "
        f"{'palm z':>6} {'oppose':>6}  digits / strategy"
    )
    for r in rows:
        first = str(r["first_contact"])
        frac = r["object_arrival_frac"] if first.startswith("object") else r["table_arrival_frac"]
        print(
            f"{r['trial']:>5} {r['object']:<8} {r['peak_speed_m_s']:>8.2f} "
            f"{r['peak_time_s']:>5.2f} {first[:6]:<6} {frac:>6.2f} "
            f"{r['closing_hand_speed_mean_m_s']:>9.3f} "
            f"{r['closing_arm_joint_speed_mean_deg_s']:>9.1f} "
            f"{r['lift_forearm_twist_deg']:>6.0f} {r['hold_table_touch_frac']:>5.2f} "
            f"{100 * r['hold_clearance_table_m']:>8.2f} {r['hold_palm_normal_z']:>6.2f} "
            f"{r['hold_thumb_opposition_frac']:>6.2f}  {r['hold_digits']} / {r['strategy']}"
        )
    for path in [csv_path, *written]:
        print(f"wrote {path}")
    return 0


def _write_replay(
    args: argparse.Namespace,
    record: dict[str, Any],
    stem: Path,
    title: str,
    doc: dict[str, Any],
    obj: str,
) -> list[str]:
    """Writes a recorded trial's replay files (series, snapshots, optional GIF, glTF)."""
    from prehension_rs import plots
    from prehension_rs.errors import TrialDivergedError
    from prehension_rs.viz.gltf import write_glb

    steps = len(record["time_s"])
    if steps < 2:
        raise TrialDivergedError(
            f"the trial diverged after {steps} control step(s) (its physics blew up: "
            "non-finite or runaway state), so there is nothing to draw; check the config's "
            "values (--set) for extreme numbers"
        )

    trials, scene = doc["trials"], doc["scene"]
    dt = float(doc["physics"]["control_dt_s"])
    written = [
        plots.plot_time_series(
            record,
            f"{stem}_series.png",
            title=title,
            score_from_s=dt * int(trials["score_from_step"]),
            table_top_z_m=float(scene["table_top_z_m"]),
        ),
        plots.plot_snapshots(
            record, f"{stem}_snapshots.png", object_kind=obj, scene=scene, title=title
        ),
    ]
    if not args.no_gif:
        written.append(
            plots.animate_trial(
                record,
                f"{stem}.gif",
                object_kind=obj,
                scene=scene,
                title=title,
                every=args.every,
                progress=not args.no_progress,
            )
        )
    # Last: a record it cannot export (a diverged trial's non-finite poses) is a GltfError.
    written.append(write_glb(record, f"{stem}.glb", object_kind=obj, config=doc))
    return [str(p) for p in written]


def _hold_text(outcome: dict[str, Any]) -> str:
    """A recorded trial's ``outcome``: its grasp steps, longest run of them and whether it
    held the object."""
    held = "yes" if bool(outcome["held"]) else "no"
    return (
        f"grasp {int(outcome['grasp_steps'])} steps, longest run "
        f"{int(outcome['longest_grasp_run'])}, held {held}"
    )


def _cmd_test_missing(args: argparse.Namespace) -> int:
    return _fail(f"test needs a name: positions or objects; see {PROG} test --help")


def _tested_genomes(args: argparse.Namespace) -> tuple[RunData, list[int], Any]:
    """The run, the replications to test and their best genomes (k, n_params) of a ``test``
    command."""
    from prehension_rs.analysis import open_run

    run = open_run(args.run_dir, args.overrides)
    reps = args.replications if args.replications else list(run.replications)
    if not reps:
        raise RunDirError(f"{args.run_dir!r} has no replication (no rep_XX directory)")
    return run, reps, np.stack([run.best_genome(rep) for rep in reps])


def _cmd_test_positions(args: argparse.Namespace) -> int:
    from prehension_rs import plots
    from prehension_rs.analysis import position_grid, position_test, write_positions_csv

    run, reps, genomes = _tested_genomes(args)
    rows = position_test(run.config, genomes, threads=args.threads, progress=not args.no_progress)
    xs, ys = position_grid(run.config)
    out = _figs_dir(args)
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
    return 0


def _cmd_test_objects(args: argparse.Namespace) -> int:
    from prehension_rs import plots
    from prehension_rs.analysis import object_test, write_objects_csv

    run, reps, genomes = _tested_genomes(args)
    rows = object_test(run.config, genomes, threads=args.threads, progress=not args.no_progress)
    out = _figs_dir(args)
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
