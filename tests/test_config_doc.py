"""The config documents itself: ``config --doc`` and docs/config.md come from the core's
schema, the table validation checks against."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from prehension_rs import _native
from prehension_rs.cli import main
from prehension_rs.config_doc import render_markdown, render_text

ROOT = Path(__file__).resolve().parents[1]
RUN_CLI = str(Path(__file__).with_name("run_cli.py"))


def _resolved_keys() -> list[str]:
    resolved = _native.Config().to_dict()
    return [f"{section}.{key}" for section, table in resolved.items() for key in table]


def test_docs_config_md_is_the_generated_reference() -> None:
    written = (ROOT / "docs" / "config.md").read_text(encoding="utf-8")
    assert written == render_markdown(), (
        "docs/config.md is stale: prehension-rs config --doc --markdown > docs/config.md"
    )


def test_the_schema_has_every_key_of_the_resolved_config() -> None:
    schema = {k["key"]: k for k in _native.config_schema()}
    keys = _resolved_keys()
    assert len(keys) > 80  # 87 since the retired physics keys left
    for key in keys:
        assert key in schema, key
        entry = schema[key]
        assert entry["meaning"] and entry["allowed"] and entry["default"], entry
    # Plus scene.test_object (absent by default) and the keys of an object table.
    extra = sorted(set(schema) - set(keys))
    assert extra == ["object.name", "object.shape", "object.size_m", "scene.test_object"]
    assert schema["physics.control_dt_s"]["unit"] == "s"
    assert schema["physics.control_dt_s"]["default"] == "0.01"
    assert schema["physics.control_dt_s"]["allowed"].startswith("[0.001, 0.02]")


def test_size_m_says_what_each_element_is() -> None:
    size = next(k for k in _native.config_schema() if k["key"] == "object.size_m")
    for words in ["sphere: [radius]", "cylinder (upright): [radius, full height]", "capsule"]:
        assert words in size["meaning"], size
    assert size["allowed"].startswith("[0.003, 0.3]"), size


def test_config_doc_prints_every_key_with_unit_default_and_range(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["config", "--doc"]) == 0
    out = capsys.readouterr().out
    assert out == render_text()
    assert "[physics]  time stepping" in out
    assert "  control_dt_s = 0.01 s\n      allowed: [0.001, 0.02]" in out
    assert "  table_half_extents_m = [0.25, 0.35] m\n      allowed: (0, 10]" in out
    sections = [line for line in out.splitlines() if line.startswith("[")]
    assert len(sections) == 12, sections
    names = {line.split(" = ")[0].strip() for line in out.splitlines() if " = " in line}
    for key in _resolved_keys():
        assert key.split(".", 1)[1] in names, key


def test_config_doc_markdown_runs_from_the_command_line(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, RUN_CLI, "config", "--doc", "--markdown"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout == render_markdown()
    assert "| `control_dt_s` | s | `0.01` | [0.001, 0.02];" in result.stdout
