"""``main``: parse, run the command under the stdout guard, and turn every error a user can
cause into one line and exit code 2."""

from __future__ import annotations

import logging
import os
import shlex
import sys
from collections.abc import Sequence
from typing import Optional

from prehension_rs._native import PrehensionError
from prehension_rs.cli._output import PROG, GuardedStdout, StderrHandler, StdoutError, fail
from prehension_rs.cli._registry import UsageError, build_parser

__all__ = ["main"]


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the command line; returns the exit code (0 ok, 2 bad input, 130 interrupted)."""
    if sys.stderr is None:  # started with standard error closed (`2>&-`): its lines are lost
        sys.stderr = open(os.devnull, "w")  # noqa: SIM115 - for the rest of the process
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        return fail(str(exc))
    except StdoutError as exc:  # a help text that cannot be written
        return fail(f"cannot write to standard output: {exc.strerror or exc}")
    except SystemExit as exc:  # --help and --version
        return exc.code if isinstance(exc.code, int) else 0
    args.command_line = shlex.join([PROG, *(sys.argv[1:] if argv is None else argv)])
    if args.command is None:
        return fail(
            "a command is required (info, config, figure, bench, script, study, evolve, demo, "
            f"report, table, plot, replay, behaviour, test); see {PROG} --help"
        )
    handler = StderrHandler()
    logger = logging.getLogger("prehension_rs")
    logger.addHandler(handler)
    if logger.level == logging.NOTSET:
        logger.setLevel(logging.INFO)
    stdout = sys.stdout = GuardedStdout(sys.stdout)
    try:
        code: int = args.func(args)
        stdout.flush()
    except StdoutError as exc:
        saved = getattr(args, "saved_in", None)
        note = f"; the run's results are saved in {saved}" if saved else ""
        return fail(f"cannot write to standard output: {exc.strerror or exc}{note}")
    except PrehensionError as exc:
        return fail(str(exc))
    except OSError as exc:
        where = f" {exc.filename!r}" if exc.filename else ""
        return fail(f"cannot access{where}: {exc.strerror or exc}")
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    finally:
        sys.stdout = stdout.inner
        logger.removeHandler(handler)
    return code
