"""Bounds that keep a config from asking for more than a machine or the physics can give:
the population's memory (issue 25, C5) and the scene's sizes and positions (C10)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from prehension_rs import _native

RUN_CLI = str(Path(__file__).with_name("run_cli.py"))


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, RUN_CLI, *args], capture_output=True, text=True, cwd=cwd, timeout=120
    )


def _one_error_line(result: subprocess.CompletedProcess[str]) -> str:
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("prehension-rs: error: "), result.stderr
    assert "Traceback" not in result.stderr
    return lines[0]


def test_evolve_refuses_a_population_whose_genomes_exceed_2_gib(tmp_path: Path) -> None:
    result = _cli(
        "evolve",
        "--set", "network.internal=1000",
        "--set", "evolution.population=100000",
        "--set", "evolution.parents=20000",
        "--out", str(tmp_path / "run"),
        "--no-progress",
        cwd=tmp_path,
    )  # fmt: skip
    line = _one_error_line(result)
    assert "evolution.population = 100000" in line, line
    assert "network.internal" in line and "2 GiB" in line, line
    assert not (tmp_path / "run" / "rep_00").exists()


def test_the_population_bound_is_a_config_error_from_the_api() -> None:
    text = "[network]\ninternal = 1000\n[evolution]\npopulation = 1000\nparents = 200\n"
    with pytest.raises(_native.ConfigError, match=r"^evolution\.population = 1000: .*2 GiB"):
        _native.Config(text)
    # The default genome (381 genes) allows far more than the population's own bound.
    assert _native.max_genomes(381) == (1 << 31) // (8 * 381)


def test_bench_refuses_more_genomes_than_2_gib_of_parameters(tmp_path: Path) -> None:
    result = _cli(
        "bench", "--set", "network.internal=1000", "--genomes", "1000000", cwd=tmp_path
    )  # fmt: skip
    line = _one_error_line(result)
    assert "--genomes 1000000" in line and "2 GiB" in line, line


@pytest.mark.parametrize("key", ["table_half_extents_m", "table_centre_xy_m", "object_xy_m"])
def test_scene_geometry_near_the_largest_float_is_refused_naming_the_key(
    key: str, tmp_path: Path
) -> None:
    result = _cli("config", "--set", f"scene.{key}=[1e308,1e308]", cwd=tmp_path)
    line = _one_error_line(result)
    assert f"scene.{key} = 1e308: must be in" in line, line


def test_a_table_of_ten_metres_is_still_accepted() -> None:
    text = _native.Config("[scene]\ntable_half_extents_m = [10.0, 10.0]\n").to_toml()
    assert "table_half_extents_m = [10.0, 10.0]" in text
