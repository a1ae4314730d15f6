"""The repository's own promises: README's commands, ``.ci/run`` and the CLI agree."""

from __future__ import annotations

import os
import re

from conftest import TESTS_DIR
from prehension_rs.cli import build_parser

ROOT = TESTS_DIR.parent
README = (ROOT / "README.md").read_text("utf-8")
CI = ROOT / ".ci" / "run"


def shell_blocks() -> list[str]:
    return [b.strip() for b in re.findall(r"```sh\n(.*?)```", README, flags=re.DOTALL)]


def test_readme_gives_the_main_job_and_one_test_command() -> None:
    blocks = shell_blocks()
    assert "pip install . && prehension-rs evolve --preset quick --out runs/quick" in blocks
    tests = [b for b in blocks if "pytest" in b]
    assert len(tests) == 1, tests
    assert len(tests[0].splitlines()) == 1, tests[0]


def test_ci_runs_the_readme_test_command_verbatim() -> None:
    (command,) = [b for b in shell_blocks() if "pytest" in b]
    lines = [line for line in CI.read_text("utf-8").splitlines() if line.strip()]
    assert lines[-1] == command
    assert "set -euo pipefail" in lines
    assert os.access(CI, os.X_OK)


def test_readme_lists_exactly_the_cli_commands() -> None:
    parser = build_parser()
    (commands,) = [a for a in parser._actions if a.dest == "command"]
    listed = set(re.findall(r"^- `(\w+)", README, flags=re.MULTILINE))
    assert listed == set(commands.choices)  # type: ignore[arg-type]
