"""End-to-end evolution runs: outputs, monotone best, resume, refusals, SIGKILL and SIGINT."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import TESTS_DIR, tiny_config
from prehension_rs import CheckpointError, ConfigError, RunDirError, evolve, resolve_config
from prehension_rs._toml import dumps, loads
from prehension_rs.evolve import HISTORY_COLUMNS, read_history


def history(out: Path, rep: int = 0) -> list[dict[str, float]]:
    return read_history(out / f"rep_{rep:02d}" / "history.csv")


def without_wall(rows: list[dict[str, float]]) -> list[dict[str, float]]:
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in rows]


@pytest.mark.slow
def test_short_run_writes_everything_and_improves(tmp_path: Path) -> None:
    config = tiny_config(generations=8)
    summary = evolve(config, tmp_path / "run", progress=False, threads=2)
    out = tmp_path / "run"
    rep = out / "rep_00"

    assert summary["complete"] and not summary["interrupted"]
    assert json.loads((out / "summary.json").read_text()) == summary
    assert (out / "config.toml").read_text() == resolve_config(dumps(config))

    rows = history(out)
    with open(rep / "history.csv", newline="") as handle:
        assert tuple(next(csv.reader(handle))) == HISTORY_COLUMNS
    assert [int(r["generation"]) for r in rows] == list(range(8))
    best = [r["best"] for r in rows]
    assert all(b1 >= b0 for b0, b1 in zip(best, best[1:])), best
    assert best[-1] > best[0], best
    for r in rows:
        assert r["worst"] <= r["mean"] <= r["best"]
        assert 0.0 <= r["best_grasp_fraction"] <= 1.0
    # 10 genomes at first, then only the 8 mutated copies each generation.
    assert [int(r["evaluations"]) for r in rows] == [10 + 8 * g for g in range(8)]
    walls = [r["wall_s"] for r in rows]
    assert walls == sorted(walls)

    best_genomes = np.load(rep / "best_genomes.npy")
    final_population = np.load(rep / "final_population.npy")
    final_fitness = np.load(rep / "final_fitness.npy")
    assert best_genomes.dtype == np.uint16 and best_genomes.shape[0] == 8
    assert final_population.dtype == np.uint16 and final_population.shape == (
        10,
        best_genomes.shape[1],
    )
    assert final_fitness.shape == (10,) and final_fitness.max() == best[-1]
    assert summary["results"][0]["best_fitness"] == best[-1]


def test_same_seed_same_run_and_replications_differ(tmp_path: Path) -> None:
    config = tiny_config(generations=3, replications=2)
    evolve(config, tmp_path / "a", progress=False)
    evolve(config, tmp_path / "b", progress=False, threads=1)
    for rep in (0, 1):
        assert without_wall(history(tmp_path / "a", rep)) == without_wall(
            history(tmp_path / "b", rep)
        )
    np.testing.assert_array_equal(
        np.load(tmp_path / "a/rep_01/final_population.npy"),
        np.load(tmp_path / "b/rep_01/final_population.npy"),
    )
    assert not np.array_equal(
        np.load(tmp_path / "a/rep_00/best_genomes.npy"),
        np.load(tmp_path / "a/rep_01/best_genomes.npy"),
    )
    evolve(config, tmp_path / "c", progress=False, seed=8)
    assert not np.array_equal(
        np.load(tmp_path / "a/rep_00/best_genomes.npy"),
        np.load(tmp_path / "c/rep_00/best_genomes.npy"),
    )


def test_keyword_overrides_go_into_the_saved_config(tmp_path: Path) -> None:
    evolve(tiny_config(), tmp_path / "run", generations=2, seed=11, progress=False)
    saved = loads((tmp_path / "run" / "config.toml").read_text())
    assert saved["evolution"]["generations"] == 2
    assert saved["evolution"]["seed"] == 11
    assert len(history(tmp_path / "run")) == 2


def test_refuses_an_out_dir_with_results_and_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "run"
    evolve(tiny_config(generations=2), out, progress=False)
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    for config in (tiny_config(generations=2), tiny_config(generations=3)):
        with pytest.raises(RunDirError, match="already holds results"):
            evolve(config, out, progress=False)
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before


def test_resume_refusals(tmp_path: Path) -> None:
    with pytest.raises(RunDirError, match="nothing to resume"):
        evolve(tiny_config(), tmp_path / "empty", resume=True, progress=False)

    out = tmp_path / "run"
    evolve(tiny_config(generations=2), out, progress=False)
    with pytest.raises(ConfigError, match=r"evolution.generations: saved 2, now 3"):
        evolve(tiny_config(generations=3), out, resume=True, progress=False)

    checkpoint = out / "rep_00" / "checkpoint.npz"
    good = checkpoint.read_bytes()
    checkpoint.write_bytes(good[: len(good) // 2])
    with pytest.raises(CheckpointError, match="corrupted or truncated"):
        evolve(tiny_config(generations=2), out, resume=True, progress=False)
    flipped = bytearray(good)
    flipped[len(good) // 3] ^= 0xFF
    checkpoint.write_bytes(bytes(flipped))
    with pytest.raises(CheckpointError):
        evolve(tiny_config(generations=2), out, resume=True, progress=False)
    checkpoint.unlink()
    with pytest.raises(CheckpointError, match="missing"):
        evolve(tiny_config(generations=2), out, resume=True, progress=False)

    # A checkpoint copied from another run (another seed) is refused.
    other = tmp_path / "other"
    evolve(tiny_config(generations=2, seed=99), other, progress=False)
    checkpoint.write_bytes((other / "rep_00" / "checkpoint.npz").read_bytes())
    with pytest.raises(CheckpointError, match="another config"):
        evolve(tiny_config(generations=2), out, resume=True, progress=False)
    # A comment added to the saved config changes no value: the run still resumes.
    checkpoint.write_bytes(good)
    config = out / "config.toml"
    config.write_text(config.read_text() + "\n# edited\n")
    evolve(tiny_config(generations=2), out, resume=True, progress=False)


def test_resume_of_a_finished_run_changes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "run"
    first = evolve(tiny_config(generations=2), out, progress=False)
    again = evolve(tiny_config(generations=2), out, resume=True, progress=False)
    assert again["results"] == first["results"]


def _cli(out: Path, *extra: str, env: dict[str, str] | None = None) -> subprocess.Popen[bytes]:
    config = out.parent / "tiny.toml"
    return subprocess.Popen(
        [
            sys.executable,
            str(TESTS_DIR / "run_cli.py"),
            "evolve",
            "--config",
            str(config),
            "--out",
            str(out),
            "--threads",
            "1",
            "--no-progress",
            *extra,
        ],
        env={**os.environ, **(env or {})},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )


def _wait_for_generations(out: Path, n: int, proc: subprocess.Popen[bytes], timeout: float) -> None:
    deadline = time.monotonic() + timeout
    path = out / "rep_00" / "history.csv"
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        if path.exists() and len(path.read_text().splitlines()) > n:
            return
        time.sleep(0.005)
    raise AssertionError(f"no {n} generations within {timeout} s")


KILL_CONFIG: dict[str, Any] = tiny_config(generations=12, replications=2)
KILL_CONFIG["trials"]["steps"] = 80
KILL_CONFIG["trials"]["score_from_step"] = 40
SLOW_FAKE = {"FAKE_EVAL_DELAY_S": "0.01"}  # only read by tests/fake_native.py


@pytest.mark.slow
def test_sigkill_mid_run_then_resume_gives_the_uninterrupted_history(tmp_path: Path) -> None:
    (tmp_path / "tiny.toml").write_text(dumps(KILL_CONFIG))
    reference = tmp_path / "reference"
    evolve(tmp_path / "tiny.toml", reference, progress=False)

    out = tmp_path / "killed"
    proc = _cli(out, env=SLOW_FAKE)
    try:
        _wait_for_generations(out, 3, proc, timeout=120)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not (out / "summary.json").exists()

    summary = evolve(tmp_path / "tiny.toml", out, resume=True, progress=False)
    assert summary["complete"]
    for rep in (0, 1):
        assert without_wall(history(out, rep)) == without_wall(history(reference, rep))
        for name in ("best_genomes.npy", "final_population.npy", "final_fitness.npy"):
            np.testing.assert_array_equal(
                np.load(out / f"rep_{rep:02d}" / name), np.load(reference / f"rep_{rep:02d}" / name)
            )


@pytest.mark.slow
def test_sigint_stops_at_a_generation_boundary_and_resumes(tmp_path: Path) -> None:
    (tmp_path / "tiny.toml").write_text(dumps(KILL_CONFIG))
    out = tmp_path / "interrupted"
    proc = _cli(out, env=SLOW_FAKE)
    _wait_for_generations(out, 2, proc, timeout=120)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    assert b"Traceback" not in stderr
    assert b"--resume" in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] and not summary["complete"]
    done = summary["results"][0]["generations_done"]
    assert len(history(out)) == done
    assert np.load(out / "rep_00" / "best_genomes.npy").shape[0] == done

    evolve(tmp_path / "tiny.toml", out, resume=True, progress=False)
    reference = tmp_path / "reference"
    evolve(tmp_path / "tiny.toml", reference, progress=False)
    assert without_wall(history(out)) == without_wall(history(reference))
