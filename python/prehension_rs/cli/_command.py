"""A row of the command table: a command's name, its help, the function that adds its
arguments and the function that runs it; or a group of subcommands (``figure``, ``test``)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from typing import Optional

__all__ = ["Command", "Subcommands", "no_arguments"]


def no_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of a group whose subcommands take them all."""


@dataclass(frozen=True)
class Subcommands:
    """The choice among a group's subcommands: its ``args`` attribute, metavar and help,
    and the subcommands in the order ``--help`` lists them."""

    dest: str
    metavar: str
    help: str
    commands: tuple[Command, ...]


@dataclass(frozen=True)
class Command:
    """One command: ``run(args)`` returns the exit code. A group's ``run`` is what its name
    alone does (a one-line error naming the subcommands)."""

    name: str
    help: str
    description: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    subcommands: Optional[Subcommands] = None
