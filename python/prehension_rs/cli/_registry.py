"""The table of commands, in the order ``--help`` lists them, and the parser built from it."""

from __future__ import annotations

import argparse
import sys
from typing import Any, NoReturn

from prehension_rs._native import __version__
from prehension_rs.cli import generalisation, running, tools, viewing
from prehension_rs.cli._command import Command
from prehension_rs.cli._output import PROG, StdoutError

__all__ = ["COMMANDS", "UsageError", "build_parser"]

COMMANDS: tuple[Command, ...] = (
    tools.INFO,
    tools.CONFIG,
    tools.FIGURE,
    tools.BENCH,
    tools.SCRIPT,
    running.STUDY,
    running.EVOLVE,
    running.DEMO,
    viewing.PLOT,
    viewing.TABLE,
    viewing.REPLAY,
    viewing.BEHAVIOUR,
    generalisation.TEST,
    viewing.REPORT,
)


class UsageError(Exception):
    """Raised instead of argparse's print-usage-and-exit."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(message)

    def _print_message(self, message: str, file: Any = None) -> None:
        """``--help`` and ``--version``: a text that cannot be written is a StdoutError
        (argparse itself drops the error and exits 0)."""
        out = file if file is not None else sys.stderr
        if not message or out is None:
            return
        try:
            out.write(message)
            out.flush()
        except OSError as exc:
            raise StdoutError(exc.errno, exc.strerror) from None


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the command (exposed for documentation and tests)."""
    parser = _Parser(
        prog=PROG,
        description="Evolution of prehension in an anthropomorphic neurorobotic arm "
        "(Massera, Cangelosi & Nolfi 2007), Rust physics with a Python front.",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    choice = parser.add_subparsers(dest="command", metavar="COMMAND", help="what to do")
    for command in COMMANDS:
        _register(choice, command)
    return parser


def _register(choice: Any, command: Command) -> None:
    """Adds ``command`` (and its subcommands) to the subparsers action ``choice``; the
    parsed namespace's ``func`` is the command's ``run``."""
    parser = choice.add_parser(command.name, help=command.help, description=command.description)
    command.add_arguments(parser)
    parser.set_defaults(func=command.run)
    sub = command.subcommands
    if sub is not None:
        nested = parser.add_subparsers(dest=sub.dest, metavar=sub.metavar, help=sub.help)
        for child in sub.commands:
            _register(nested, child)
