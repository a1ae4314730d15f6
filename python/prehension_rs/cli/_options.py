"""The argument types and the option groups that several commands share, each defined once:
the config group (``--preset``, ``--config``, ``--set``), a run directory with its
``--out`` and ``--set``, ``--replication``, ``--trial``, ``--threads``, ``--no-progress``
and the GIF group."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

from prehension_rs._native import Config, thread_limit
from prehension_rs.config import PRESETS, load_config

if TYPE_CHECKING:
    from prehension_rs.analysis import RunData

THREADS_HELP = "worker threads, at most 4 per CPU and 1024 (default: all cores)"

RUN_DIR_HELP = "a run directory made by evolve"


# --- argument types: each names its kind in argparse's "invalid <kind> value" ----------------


def int_at_least(lowest: int) -> Any:
    """An integer >= ``lowest``."""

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


def int_within(lowest: int, highest: int) -> Any:
    """An integer from ``lowest`` to ``highest``."""

    def parse(text: str) -> int:
        value: int = int_at_least(lowest)(text)
        if value > highest:
            raise argparse.ArgumentTypeError(f"must be <= {highest}, got {value}")
        return value

    parse.__name__ = "integer"
    return parse


def positive_float(text: str) -> float:
    """A finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


positive_float.__name__ = "number"


def nonempty(text: str) -> str:
    """A path that is not empty."""
    # Path("") is the current directory: an empty --out would write there.
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a path, got an empty string")
    return text


nonempty.__name__ = "path"


def one_of(*names: str) -> Any:
    """One of ``names``."""

    def parse(text: str) -> str:
        if text not in names:
            raise argparse.ArgumentTypeError(f"expected {' or '.join(names)}, got {text!r}")
        return text

    parse.__name__ = "name"
    return parse


def trial_choice(text: str) -> Any:
    """A trial's index or its name (best, worst, first-failed)."""
    from prehension_rs.trial_choice import parse_trial

    try:
        return parse_trial(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


trial_choice.__name__ = "trial"


# --- option groups ----------------------------------------------------------------------------


def add_config_options(parser: argparse.ArgumentParser, *, resume: bool = False) -> None:
    """The config group of every command that builds a config: ``--preset``, ``--config``
    and ``--set``, applied in that order (:func:`resolved_config`); ``resume`` adds evolve's
    note."""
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
        type=nonempty,
        metavar="FILE",
        help="TOML config merged over the preset (keys as printed by `prehension-rs config`)",
    )
    add_set_option(
        parser,
        "override one key; VALUE is a TOML literal (3, 0.5, true, [1, 2]) or else a string; "
        "repeatable",
    )


def config_file(value: Optional[str]) -> Optional[Path]:
    """A ``--config`` value as a path."""
    # A --config value is a file name; a plain str would be read as TOML text.
    return None if value is None else Path(value)


def resolved_config(args: argparse.Namespace) -> Config:
    """The resolved config of the config group (the paper's preset if none is given)."""
    preset = "paper" if args.preset is None else args.preset  # "" is refused, not the paper's
    return load_config(preset, config_file(args.config), args.overrides)


def add_set_option(parser: argparse.ArgumentParser, text: str) -> None:
    """``--set SECTION.KEY=VALUE``, repeatable, into ``args.overrides`` (``text``: its help)."""
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help=text,
    )


#: ``--every``'s default: every 4th control step animated.
ANIMATION_EVERY = 4


def add_animation_options(
    parser: argparse.ArgumentParser, *, every: int = ANIMATION_EVERY, given: bool = False
) -> None:
    """The GIF group: ``--every`` (default ``every``) and ``--no-gif``. With ``given``,
    ``--every`` is None unless given (for a command that refuses it where it shapes
    nothing), and the command puts ``every`` in its place."""
    parser.add_argument(
        "--every",
        type=int_at_least(1),
        default=None if given else every,
        metavar="N",
        help=f"animate every N-th control step (default {every})",
    )
    parser.add_argument(
        "--no-gif", action="store_true", help="skip the GIF animation (the .glb is written)"
    )


def replay_options(args: argparse.Namespace) -> dict[str, Any]:
    """The GIF group (and ``--no-progress``) as the keywords of
    :func:`prehension_rs.replay_files.write_replay_files`."""
    return {"gif": not args.no_gif, "every": args.every, "progress": not args.no_progress}


def threads_here(value: Optional[int]) -> Optional[str]:
    """Why ``--threads value`` is more than an evaluator on this machine takes (the core's
    rule), or None if it is not."""
    most, rule = thread_limit()
    if value is None or value <= most:
        return None
    return f"must be {rule}, got {value}; leave --threads out for every core"


def _thread_count(text: str) -> int:
    """A ``--threads`` value for this machine's evaluator."""
    value: int = int_at_least(1)(text)
    refused = threads_here(value)
    if refused:
        raise argparse.ArgumentTypeError(refused)
    return value


_thread_count.__name__ = "integer"


def add_threads_option(
    parser: argparse.ArgumentParser, extra: str = "", *, here: bool = True
) -> None:
    """``--threads N``, the same on every command (``extra`` adds to its help); checked
    against this machine's limit unless ``here`` is False (a command whose threads may run
    elsewhere, which checks them with :func:`threads_here` where they do not)."""
    kind = _thread_count if here else int_at_least(1)
    parser.add_argument("--threads", type=kind, metavar="N", help=THREADS_HELP + extra)


def add_progress_option(parser: argparse.ArgumentParser) -> None:
    """``--no-progress``, the same on every command that draws a progress bar."""
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress bars (for logs and CI)"
    )


def add_trial_option(parser: argparse.ArgumentParser, text: str, **kwargs: Any) -> None:
    """``--trial I``, a trial's index (``text``: its help; ``kwargs``: e.g. its ``dest``)."""
    parser.add_argument("--trial", type=int_at_least(0), metavar="I", help=text, **kwargs)


def add_replication_option(parser: argparse._ActionsContainer, *, several: bool = False) -> None:
    """``--replication K``: which replication of RUN_DIR (default: the best one, whose last
    best genome has the highest F); with ``several``, one or more (default: all). The
    plural ``--replications`` is evolve's count; on the test commands it stays a hidden
    alias of ``--replication``."""
    if several:
        parser.add_argument(
            "--replication",
            dest="replications",
            type=int_at_least(0),
            nargs="+",
            metavar="K",
            help="replications to test, one or more (default: all)",
        )
        parser.add_argument(
            "--replications",
            dest="replications",
            type=int_at_least(0),
            nargs="+",
            help=argparse.SUPPRESS,
        )
        return
    parser.add_argument(
        "--replication",
        type=int_at_least(0),
        metavar="K",
        help="replication whose last best genome to use (default: the best replication, "
        "whose last best F is highest)",
    )


def add_genome_option(parser: argparse.ArgumentParser, verb: str, note: str = "") -> None:
    """``--genome FILE.npy``: a genome file in place of a replication's best (``verb``
    starts its help, ``note`` ends it)."""
    parser.add_argument(
        "--genome",
        type=nonempty,
        metavar="FILE.npy",
        help=f"{verb} this genome instead ((n_params,) uint16, or the last row of a 2-D "
        f"array){note}",
    )


def chosen_genome(run: RunData, args: argparse.Namespace) -> tuple[Any, str, Optional[int]]:
    """The genome of ``--genome`` or ``--replication`` (default: the best replication), its
    label (the file's stem, or ``rKK``) and its replication (None for a file)."""
    from prehension_rs.analysis import best_replication

    if args.genome is not None:
        return run.genome_file(args.genome), Path(args.genome).stem, None
    rep = args.replication if args.replication is not None else best_replication(run)
    return run.best_genome(rep), f"r{rep:02d}", rep


def add_run_dir(parser: argparse.ArgumentParser, text: str = RUN_DIR_HELP) -> None:
    """The positional ``RUN_DIR`` (``text``: its help)."""
    parser.add_argument("run_dir", type=nonempty, metavar="RUN_DIR", help=text)


def add_run_options(
    parser: argparse.ArgumentParser,
    *,
    threads: bool = True,
    replications: bool = False,
    best: str = "",
) -> None:
    """The group of a command that writes files about a run: ``RUN_DIR``, ``--out`` (into
    :func:`figs_dir`), ``--set``, and optionally ``--replication`` (several), ``--threads``
    and ``--no-progress``. With ``best`` (a help text) and ``replications``, ``--best N``
    too, which excludes ``--replication``."""
    add_run_dir(parser)
    parser.add_argument(
        "--out",
        type=nonempty,
        metavar="DIR",
        help="where to write the files (default: RUN_DIR/figs, which must not be a symlink)",
    )
    add_set_option(
        parser,
        "override one key of the run's config.toml (e.g. sensors.touch=false); repeatable",
    )
    if replications:
        target = parser.add_mutually_exclusive_group() if best else parser
        add_replication_option(target, several=True)
        if best:
            target.add_argument("--best", type=int_at_least(1), metavar="N", help=best)
    if threads:
        add_threads_option(parser)
        add_progress_option(parser)


def figs_dir(args: argparse.Namespace) -> Path:
    """Where a run command writes its files, checked before the work and made by it:
    ``--out``, which must not exist as anything but a directory (RunDirError naming
    ``--out``: :func:`~prehension_rs._files.check_out_dir`), else ``RUN_DIR/figs``, which
    also must not be a symlink (a planted one would send the files anywhere; RunDirError:
    :func:`~prehension_rs._files.default_dir`)."""
    from prehension_rs._files import check_out_dir, default_dir
    from prehension_rs.run_dir import FIGS_DIR

    if args.out:
        return check_out_dir(args.out, "--out")
    return default_dir(Path(args.run_dir) / FIGS_DIR, "remove it, or pass --out DIR")
