"""End-to-end evolution runs: outputs, monotone best, resume, refusals, SIGKILL and SIGINT,
concurrent replications."""

from __future__ import annotations

import csv
import json
import logging
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import TESTS_DIR, tiny_config
from prehension_rs import (
    CheckpointError,
    Config,
    ConfigError,
    Evaluator,
    RunDirError,
    evolve,
)
from prehension_rs._toml import dumps, loads
from prehension_rs.cli import main
from prehension_rs.evolve import BEST_TRIAL_COLUMNS, HISTORY_COLUMNS, describe_result, read_history
from prehension_rs.run_dir import open_run


def history(out: Path, rep: int = 0) -> list[dict[str, float]]:
    return read_history(out / f"rep_{rep:02d}" / "history.csv")


def without_wall(rows: list[dict[str, float]]) -> list[dict[str, float]]:
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in rows]


def rewrite_checkpoint(path: Path, *, drop: tuple[str, ...] = (), **arrays: Any) -> None:
    """Rewrite the checkpoint at ``path`` as an older version (or a hand) would have written
    it: without the arrays ``drop``, with ``arrays`` set."""
    with np.load(path) as data:
        kept = {key: data[key] for key in data.files if key not in drop}
    kept.update((key, np.array(value)) for key, value in arrays.items())
    np.savez(path, **kept)


def assert_identical_replications(da: Path, db: Path) -> None:
    """Two replication directories hold byte-for-byte the same results, apart from the
    measured wall times."""
    lines_a, lines_b = (
        [line.rsplit(",", 1)[0] for line in (d / "history.csv").read_text().splitlines()]
        for d in (da, db)
    )
    assert lines_a == lines_b, da.name  # wall_s is the last column
    for name in RESULT_FILES:
        assert (da / name).read_bytes() == (db / name).read_bytes(), (da.name, name)
    with np.load(da / "checkpoint.npz") as ca, np.load(db / "checkpoint.npz") as cb:
        assert ca.files == cb.files
        for key in ca.files:
            left, right = ca[key], cb[key]
            if key == "history":
                left, right = left[:, :-1], right[:, :-1]
            assert left.dtype == right.dtype and left.tobytes() == right.tobytes(), key


@pytest.mark.slow
def test_short_run_writes_everything_and_improves(tmp_path: Path) -> None:
    config = tiny_config(generations=8)
    summary = evolve(config, tmp_path / "run", progress=False, threads=2)
    out = tmp_path / "run"
    rep = out / "rep_00"

    assert summary["complete"] and not summary["interrupted"]
    assert json.loads((out / "summary.json").read_text()) == summary
    assert (out / "config.toml").read_text() == Config(config).to_toml()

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
    with pytest.raises(ConfigError, match=r"evolution\.seed: saved 7, now 8"):
        evolve(tiny_config(generations=2, seed=8), out, resume=True, progress=False)
    with pytest.raises(ConfigError, match=r"evolution\.generations can only grow.*saved 2, now 1"):
        evolve(tiny_config(generations=1), out, resume=True, progress=False)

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


@pytest.fixture(scope="module")
def kill_reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The uninterrupted run of KILL_CONFIG."""
    reference = tmp_path_factory.mktemp("kill") / "reference"
    evolve(KILL_CONFIG, reference, progress=False)
    return reference


@pytest.mark.slow
@pytest.mark.parametrize("concurrent", [1, 2])
def test_sigkill_mid_run_then_resume_gives_the_uninterrupted_history(
    tmp_path: Path, kill_reference: Path, concurrent: int
) -> None:
    (tmp_path / "tiny.toml").write_text(dumps(KILL_CONFIG))
    reference = kill_reference

    out = tmp_path / "killed"
    proc = _cli(out, "--concurrent", str(concurrent))
    try:
        _wait_for_generations(out, 3, proc, timeout=120)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not (out / "summary.json").exists()

    summary = evolve(
        tmp_path / "tiny.toml", out, resume=True, progress=False, concurrent=concurrent
    )
    assert summary["complete"]
    for rep in (0, 1):
        assert without_wall(history(out, rep)) == without_wall(history(reference, rep))
        for name in ("best_genomes.npy", "final_population.npy", "final_fitness.npy"):
            np.testing.assert_array_equal(
                np.load(out / f"rep_{rep:02d}" / name), np.load(reference / f"rep_{rep:02d}" / name)
            )


@pytest.mark.slow
def test_sigint_stops_at_a_generation_boundary_and_resumes(
    tmp_path: Path, kill_reference: Path
) -> None:
    (tmp_path / "tiny.toml").write_text(dumps(KILL_CONFIG))
    out = tmp_path / "interrupted"
    proc = _cli(out)
    _wait_for_generations(out, 2, proc, timeout=120)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    assert b"Traceback" not in stderr
    assert b"Ctrl-C: stopping after the current generation" in stderr
    assert b"--resume" in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] and not summary["complete"]
    done = summary["results"][0]["generations_done"]
    assert len(history(out)) == done
    assert np.load(out / "rep_00" / "best_genomes.npy").shape[0] == done

    evolve(tmp_path / "tiny.toml", out, resume=True, progress=False)
    assert without_wall(history(out)) == without_wall(history(kill_reference))


# --- concurrent replications -----------------------------------------------------------

CONCURRENT_CONFIG: dict[str, Any] = tiny_config(generations=4, replications=3)
RESULT_FILES = ("best_genomes.npy", "final_population.npy", "final_fitness.npy")


@pytest.fixture(scope="module")
def sequential_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """CONCURRENT_CONFIG with one replication after the other (the default)."""
    out = tmp_path_factory.mktemp("sequential") / "run"
    evolve(CONCURRENT_CONFIG, out, progress=False)
    return out


def assert_identical_runs(a: Path, b: Path, replications: int = 3) -> None:
    """Byte-for-byte the same results, apart from the measured wall times."""
    for rep in range(replications):
        assert_identical_replications(a / f"rep_{rep:02d}", b / f"rep_{rep:02d}")
    summaries = [json.loads((d / "summary.json").read_text()) for d in (a, b)]
    for summary in summaries:
        for result in summary["results"]:
            del result["wall_s"]
    assert summaries[0] == summaries[1]


@pytest.mark.slow
@pytest.mark.parametrize("concurrent", [2, 3, 5])
def test_concurrent_replications_give_the_sequential_run(
    sequential_run: Path, tmp_path: Path, concurrent: int
) -> None:
    # 2: the third replication takes the first free place; 5: more places than replications.
    (tmp_path / "tiny.toml").write_text(dumps(CONCURRENT_CONFIG))
    out = tmp_path / "run"
    argv = ["evolve", "--config", str(tmp_path / "tiny.toml"), "--out", str(out)]
    assert main([*argv, "--no-progress", "--concurrent", str(concurrent)]) == 0
    assert_identical_runs(sequential_run, out)


class _CtrlCAfter:
    """The local evaluator, pressing Ctrl-C during its ``calls``-th ``evaluate_trials``: the
    run stops cleanly at the end of that generation."""

    def __init__(self, resolved: str, threads: int | None, calls: int) -> None:
        self._evaluator = Evaluator(resolved, threads)
        self.n_params = self._evaluator.n_params
        self.batches: list[int] = []  # genomes of each evaluate_trials
        self._calls = calls

    def evaluate_trials(self, genes: Any) -> Any:
        self.batches.append(len(genes))
        if len(self.batches) == self._calls:
            signal.raise_signal(signal.SIGINT)
        return self._evaluator.evaluate_trials(genes)


def test_a_stopped_run_resumes_with_replications_at_different_generations(
    sequential_run: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    first = _CtrlCAfter(Config(CONCURRENT_CONFIG).to_toml(), None, calls=6)
    summary = evolve(CONCURRENT_CONFIG, out, progress=False, backend=lambda r, t: first)
    # One after the other: replication 0 has its 4 generations, replication 1 two.
    assert summary["interrupted"]
    assert [r["generations_done"] for r in summary["results"]] == [4, 2]
    assert not (out / "rep_02").exists()

    # Together: 1 (at generation 2) and 2 (new) share a batch, then 2 goes on alone.
    second = _CtrlCAfter(Config(CONCURRENT_CONFIG).to_toml(), None, calls=0)
    summary = evolve(
        CONCURRENT_CONFIG,
        out,
        resume=True,
        progress=False,
        concurrent=3,
        backend=lambda r, t: second,
    )
    assert summary["complete"]
    assert second.batches == [8 + 10, 8 + 8, 8, 8]
    assert_identical_runs(sequential_run, out)


def test_a_concurrent_run_stopped_part_way_resumes_to_the_same_run(
    sequential_run: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    first = _CtrlCAfter(Config(CONCURRENT_CONFIG).to_toml(), None, calls=2)
    summary = evolve(
        CONCURRENT_CONFIG, out, progress=False, concurrent=3, backend=lambda r, t: first
    )
    assert first.batches == [30, 24]  # every replication's genomes in one call
    assert [r["generations_done"] for r in summary["results"]] == [2, 2, 2]
    # Fewer places on resume: replication 2 joins, with its 2 generations, when 0 finishes.
    summary = evolve(CONCURRENT_CONFIG, out, resume=True, progress=True, concurrent=2)
    assert summary["complete"]
    assert_identical_runs(sequential_run, out)


def test_best_genomes_are_never_evaluated_again_also_after_a_resume(
    sequential_run: Path, tmp_path: Path
) -> None:
    """The history's best-genome columns come from the outcomes of the evaluation that gave
    the fitness (issue 14): one evaluate_trials per generation, of the new genomes only, and
    no second simulation of the best genome, also after a resume."""
    resolved = Config(CONCURRENT_CONFIG).to_toml()
    bests = [np.load(sequential_run / f"rep_{rep:02d}" / "best_genomes.npy") for rep in range(3)]
    # Stop replication 1 or 2 after k of its 4 generations where its best genome at the resume
    # is the one its checkpoint holds: its metrics are in the history. Which stop point keeps
    # its best depends on the physics, so the first that does is used.
    stops = [(rep, k) for rep in (1, 2) for k in (1, 2, 3)]
    kept = [(rep, k) for rep, k in stops if np.array_equal(bests[rep][k], bests[rep][k - 1])]
    assert kept, "no replication keeps its best genome across any stop point"
    rep, k = kept[0]
    out = tmp_path / "run"
    first = _CtrlCAfter(resolved, None, calls=4 * rep + k)
    evolve(CONCURRENT_CONFIG, out, progress=False, backend=lambda r, t: first)
    second = _CtrlCAfter(resolved, None, calls=0)
    evolve(CONCURRENT_CONFIG, out, resume=True, progress=False, backend=lambda r, t: second)
    assert_identical_runs(sequential_run, out)
    starts = [4 if r < rep else k if r == rep else 0 for r in range(3)]
    histories = [history(out, r) for r in range(3)]
    added = [
        h[-1]["evaluations"] - (h[start - 1]["evaluations"] if start else 0)
        for h, start in zip(histories, starts)
    ]
    assert len(second.batches) == sum(4 - start for start in starts)
    assert sum(second.batches) == sum(added)


@pytest.mark.parametrize("value", ["0", "-1"])
def test_concurrent_below_one_is_one_line_and_exit_2(
    value: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert main(["evolve", "--preset", "quick", "--out", str(out), "--concurrent", value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"prehension-rs: error: argument --concurrent: must be >= 1, got {value}"]
    with pytest.raises(ConfigError, match="concurrent must be an integer >= 1, got 0"):
        evolve(tiny_config(), out, progress=False, concurrent=0)
    assert not out.exists()


def test_early_termination_selects_the_same_genomes_and_logs_the_same_best(
    tmp_path: Path,
) -> None:
    """evolution.early_stop stops the genomes that cannot be selected. With no grasp term the
    most a step can add is 1, so the bound bites often in this small run."""

    def run(early: bool) -> Path:
        config = tiny_config(generations=6, seed=3)
        config["trials"]["grasp_weight"] = 0
        config["evolution"]["early_stop"] = early
        out = tmp_path / f"early_{early}"
        evolve(config, out, progress=False, threads=2)
        return out / "rep_00"

    plain, early = run(False), run(True)
    rows_p, rows_e = read_history(plain / "history.csv"), read_history(early / "history.csv")
    assert [r["best"] for r in rows_p] == [r["best"] for r in rows_e]
    assert [r["best_grasp_fraction"] for r in rows_p] == [r["best_grasp_fraction"] for r in rows_e]
    for name in ("best_genomes.npy", "final_population.npy"):
        assert (plain / name).read_bytes() == (early / name).read_bytes(), name
    # Stopped genomes carry an upper bound of their fitness, never a lower one...
    assert all(e["mean"] >= p["mean"] for p, e in zip(rows_p, rows_e))
    # ...and some were stopped: the final generation's fitness differs only where bounded.
    fp, fe = np.load(plain / "final_fitness.npy"), np.load(early / "final_fitness.npy")
    bounded = fe != fp
    assert bounded.any()
    assert (fe[bounded] > fp[bounded]).all()
    parents = np.sort(fp)[::-1][:2]
    assert (fe[bounded] < parents.min()).all()


def synthetic_holds(genes: np.ndarray, n_trials: int) -> dict[str, np.ndarray]:
    """Per-trial hold metrics made up from the genes, unlike a tiny run's (where nothing is
    ever grasped): trial 0's vary with every gene, the other trials always hold the object
    for 150 steps at 0.5 m."""
    key = genes.astype(np.int64).sum(axis=1)[:, None]
    first = np.arange(n_trials) == 0
    longest = np.where(first, key % 200, 150)
    at_end = np.where(first, key % 3 != 0, True)
    return {
        "grasp_steps": longest + key % 5,
        "longest_grasp_run": longest,
        "grasped_at_end": at_end,
        "held": (longest >= 100) & at_end,
        "min_distance_m": np.where(first, 0.01 + 0.4 * (key % 997) / 997.0, 0.5),
    }


class _SyntheticHolds:
    """The local evaluator, with the hold metrics of ``evaluate_trials`` replaced by
    :func:`synthetic_holds`."""

    def __init__(self, resolved: str, threads: int | None) -> None:
        self._evaluator = Evaluator(resolved, threads)
        self.n_params = self._evaluator.n_params

    def evaluate_trials(self, genes: Any) -> Any:
        details = dict(self._evaluator.evaluate_trials(genes))
        details.update(synthetic_holds(np.asarray(genes), self._evaluator.n_trials))
        return details


def test_history_has_the_hold_metrics_of_each_best_genome(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    summary = evolve(tiny_config(generations=6), out, backend=_SyntheticHolds, progress=True)
    rows = history(out)
    bests = np.load(out / "rep_00" / "best_genomes.npy")
    assert len(rows) == len(bests) == 6
    for row, genome in zip(rows, bests):
        holds = synthetic_holds(genome[None, :], 2)
        assert row["best_grasped_trials"] == int(np.sum(holds["grasp_steps"] > 0))
        assert row["best_held_trials"] == int(holds["held"].sum())
        assert row["best_longest_grasp_run"] == int(holds["longest_grasp_run"].max())
        assert row["best_min_distance_m"] == float(holds["min_distance_m"].min())
        assert row["best_grasp_fraction"] == holds["grasp_steps"].sum() / (2 * 20)
        for name in ("best_grasped_trials", "best_held_trials", "best_longest_grasp_run"):
            assert isinstance(row[name], int), name
    # The summary has the last best genome's, and the progress bar its held trials.
    result = summary["results"][0]
    last = rows[-1]
    assert result["trials"] == 2
    for name in BEST_TRIAL_COLUMNS:
        assert result[name] == last[name], name
    assert f"held={last['best_held_trials']}/2" in capsys.readouterr().err
    # Trial 1 holds: a count of held trials that were never counted would show.
    assert all(r["best_held_trials"] >= 1 for r in rows)
    assert all(r["best_min_distance_m"] < 0.5 for r in rows)


def test_a_checkpoint_without_the_hold_columns_resumes(tmp_path: Path) -> None:
    """A run saved before the hold columns (the first history layout) resumes: its old rows
    read NaN there, the new ones are measured, everything else is the uninterrupted run's."""
    config = tiny_config(generations=4)
    reference = tmp_path / "reference"
    evolve(config, reference, progress=False)
    out = tmp_path / "run"
    stopper = _CtrlCAfter(Config(config).to_toml(), None, calls=2)
    evolve(config, out, progress=False, backend=lambda r, t: stopper)
    assert len(history(out)) == 2
    # Back to the first layout: no hold columns in the checkpoint or in history.csv.
    old = [c for c in HISTORY_COLUMNS if c not in BEST_TRIAL_COLUMNS[1:]]
    keep = [HISTORY_COLUMNS.index(c) for c in old]
    checkpoint = out / "rep_00" / "checkpoint.npz"
    with np.load(checkpoint) as data:
        arrays = {key: data[key] for key in data.files}
    arrays["history"] = arrays["history"][:, keep]
    np.savez(checkpoint, **arrays)
    csv_path = out / "rep_00" / "history.csv"
    lines = [line.split(",") for line in csv_path.read_text().splitlines()]
    csv_path.write_text("".join(",".join(line[i] for i in keep) + "\n" for line in lines))
    # An old history.csv reads, with the hold columns NaN.
    assert all(np.isnan(r["best_held_trials"]) for r in history(out))

    evolve(config, out, resume=True, progress=False)
    rows, ref = history(out), history(reference)
    assert [int(r["generation"]) for r in rows] == [0, 1, 2, 3]
    for row, ref_row in zip(rows, ref):
        assert {k: row[k] for k in old if k != "wall_s"} == {
            k: ref_row[k] for k in old if k != "wall_s"
        }
    for name in BEST_TRIAL_COLUMNS[1:]:
        assert all(np.isnan(r[name]) for r in rows[:2]), name
        # Measured again from the resumed generation on, even for an unchanged best genome.
        assert [r[name] for r in rows[2:]] == [r[name] for r in ref[2:]], name
    assert "nan" in csv_path.read_text()


def test_a_run_saved_before_a_config_key_existed_resumes_to_the_same_history(
    tmp_path: Path,
) -> None:
    """A config.toml of an older version lacks keys added since (here the grasp rule's):
    the current defaults keep the old behaviour, so the run resumes as if never stopped."""
    from prehension_rs.config import config_digest

    config = tiny_config(generations=4)
    reference = tmp_path / "reference"
    evolve(config, reference, progress=False)
    out = tmp_path / "run"
    stopper = _CtrlCAfter(Config(config).to_toml(), None, calls=2)
    evolve(config, out, progress=False, backend=lambda r, t: stopper)
    saved = out / "config.toml"
    old = "".join(
        line
        for line in saved.read_text().splitlines(keepends=True)
        if not line.startswith(("grasp_rule", "grasp_max_slip_m_s"))
    )
    assert old != saved.read_text()
    saved.write_text(old)
    checkpoint = out / "rep_00" / "checkpoint.npz"
    with np.load(checkpoint) as data:
        arrays = {key: data[key] for key in data.files}
    # What the older version wrote: the digest of its own config text.
    arrays["config_sha256"] = np.array(config_digest(old))
    np.savez(checkpoint, **arrays)

    evolve(config, out, resume=True, progress=False)
    assert without_wall(history(out)) == without_wall(history(reference))
    assert saved.read_text() == old  # the run keeps its own record
    # A key that really differs is still refused.
    with pytest.raises(ConfigError, match="grasp_rule"):
        evolve(
            {**config, "trials": {**config["trials"], "grasp_rule": "with_hand"}},
            out,
            resume=True,
            progress=False,
        )


def test_describe_result_says_how_the_best_genome_did() -> None:
    result = {
        "replication": 0,
        "trials": 6,
        "best_fitness": 0.0007,
        "best_min_distance_m": 0.0312,
        "best_grasped_trials": 2,
        "best_held_trials": 0,
        "best_longest_grasp_run": 6,
    }
    assert describe_result(result) == (
        "rep 0: best F 0.0007, closest approach 3.1 cm, grasped in 2/6 trials, "
        "held in 0/6 (longest grasp 6 steps)"
    )
    assert describe_result({"replication": 3}) == "rep 3: no generation yet"
    # Every trial diverged: no closest approach.
    diverged = {**result, "best_min_distance_m": None, "best_grasped_trials": 0}
    assert describe_result(diverged) == (
        "rep 0: best F 0.0007, grasped in 0/6 trials, held in 0/6 (longest grasp 6 steps)"
    )


def test_evolve_ends_with_a_plain_summary_per_replication(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "tiny.toml").write_text(dumps(tiny_config(generations=2, replications=2)))
    out = tmp_path / "run"
    argv = ["evolve", "--config", str(tmp_path / "tiny.toml"), "--out", str(out)]
    assert main([*argv, "--no-progress"]) == 0
    printed = capsys.readouterr().out.splitlines()
    summary = json.loads((out / "summary.json").read_text())
    for rep, result in enumerate(summary["results"]):
        last = history(out, rep)[-1]
        assert result["best_min_distance_m"] == last["best_min_distance_m"] > 0.0
        assert result["best_held_trials"] == last["best_held_trials"]
        closest = f"{100 * last['best_min_distance_m']:.1f}"
        assert printed[rep] == (
            f"rep {rep}: best F {last['best']:.4g}, closest approach {closest} cm, "
            f"grasped in {last['best_grasped_trials']}/2 trials, "
            f"held in {last['best_held_trials']}/2 "
            f"(longest grasp {last['best_longest_grasp_run']} steps)"
        )
    assert printed[2].startswith("done: best fitness")
    # Then the next commands, with the best genome's best trial (evaluated again) filled in.
    best = summary["best"]["replication"]
    genome = np.load(out / f"rep_{best:02d}" / "best_genomes.npy")[-1]
    per_trial = Evaluator(Config(tiny_config()), 1).evaluate_trials(genome[None, :])["fitness"][0]
    trial = int(np.argmax(per_trial))
    assert printed[3] == "next:"
    assert f"replay {out} --replication {best} --trial {trial} " in printed[5]
    assert f"(F {2 * per_trial[trial]:.3f} of 1)" in printed[5]


def test_without_bars_a_run_logs_its_budget_and_a_line_per_generation(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "tiny.toml").write_text(dumps(tiny_config(generations=3, replications=2)))
    out = tmp_path / "run"
    argv = ["evolve", "--config", str(tmp_path / "tiny.toml"), "--out", str(out)]
    assert main([*argv, "--no-progress"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith(
        "prehension-rs: budget: 2 replication(s) x 3 generations, population 10 (2 parents x 5 "
        "copies), 2 trials per genome: at most 52 evaluations"
    )
    assert "1/501 = 0.0020" in err[1] and "adds about 1/2 = 0.500" in err[1]
    lines = [line for line in err if " gen " in line]
    assert len(lines) == 6
    for rep in (0, 1):
        mine = [line for line in lines if line.startswith(f"prehension-rs: rep {rep:02d} gen ")]
        assert len(mine) == 3
        for g, (line, row) in enumerate(zip(mine, history(out, rep))):
            assert line.startswith(
                f"prehension-rs: rep {rep:02d} gen {g} ({g + 1}/3): best F {row['best']:.5f}"
            )
            assert f"held {int(row['best_held_trials'])}/2" in line
    # The time left is the run's: both replications' generations, less those done so far.
    said = [re.search(r"; the run has (\d+) (generations?) left, about ", line) for line in lines]
    found = [(int(m.group(1)), m.group(2)) for m in said if m]
    left = [n for n, _ in found]
    assert left in ([5, 4, 3, 2, 1, 0], [4, 4, 2, 2, 0, 0])  # one after another, or together
    assert all((word == "generation") == (n == 1) for n, word in found)


# --- evolution.trial_order: the parent's weakest trials first -----------------------------


def ordered_config(order: str, generations: int = 6) -> dict[str, Any]:
    """A tiny run where early termination bites (no grasp term) and the order matters
    (6 trials)."""
    config: dict[str, Any] = tiny_config(generations=generations, seed=3)
    config["trials"].update(count=6, grasp_weight=0)
    config["evolution"].update(early_stop=True, trial_order=order)
    return config


class _Counting:
    """The local evaluator, counting the trials it simulates (started, also those a genome
    stopped in) and keeping the orders it is given; presses Ctrl-C during its
    ``stop_at``-th ``evaluate_trials`` (0: never)."""

    def __init__(self, resolved: str, threads: int | None, stop_at: int = 0) -> None:
        self._evaluator = Evaluator(resolved, threads)
        self.n_params = self._evaluator.n_params
        self.trials = 0
        self.orders: list[np.ndarray | None] = []
        self._stop_at = stop_at

    def evaluate_trials(self, genes: Any, bounds: Any = None, orders: Any = None) -> Any:
        self.orders.append(None if orders is None else np.asarray(orders))
        if len(self.orders) == self._stop_at:
            signal.raise_signal(signal.SIGINT)
        if bounds is None:
            out = self._evaluator.evaluate_trials(genes)
        else:
            out = self._evaluator.evaluate_trials(genes, bounds=bounds, orders=orders)
        self.trials += int((np.isfinite(out["min_distance_m"]) | out["diverged"]).sum())
        return out


def _counted_run(config: dict[str, Any], out: Path, **kwargs: Any) -> _Counting:
    counting = _Counting(Config(config).to_toml(), 2, stop_at=kwargs.pop("stop_at", 0))
    evolve(config, out, progress=False, backend=lambda r, t: counting, **kwargs)
    return counting


#: The history columns that early termination leaves alone (mean and min include the upper
#: bounds of stopped genomes, which depend on where they stopped).
_SELECTION_COLUMNS = ("generation", "best", *BEST_TRIAL_COLUMNS, "evaluations")

#: The values of evolution.trial_order.
TRIALS = ("trial", "parent_weakest_first")


def test_parent_weakest_first_selects_the_same_genomes_with_no_more_trials(
    tmp_path: Path,
) -> None:
    runs = {order: _counted_run(ordered_config(order), tmp_path / order) for order in TRIALS}
    trial, weakest = (tmp_path / order / "rep_00" for order in TRIALS)
    rows_t, rows_w = history(tmp_path / "trial"), history(tmp_path / "parent_weakest_first")
    assert len(rows_t) == 6
    for name in _SELECTION_COLUMNS:
        assert [r[name] for r in rows_t] == [r[name] for r in rows_w], name
    for name in ("best_genomes.npy", "final_population.npy"):
        assert (trial / name).read_bytes() == (weakest / name).read_bytes(), name
    # Only stopped genomes' fitness (an upper bound below every parent's) may differ.
    ft, fw = np.load(trial / "final_fitness.npy"), np.load(weakest / "final_fitness.npy")
    parents = np.sort(ft)[::-1][:2].min()
    differ = ft != fw
    assert (ft[differ] < parents).all() and (fw[differ] < parents).all()
    # Trial order gives no orders; the other one gives trial order in generation 0 (no
    # parent) and its parents' orders afterwards, some of them not trial order.
    assert all(o is None for o in runs["trial"].orders)
    given = [o for o in runs["parent_weakest_first"].orders if o is not None]
    assert len(given) == 6
    assert (given[0] == np.arange(6)).all()
    assert any((o != np.arange(6)).any() for o in given[1:])
    # The same selection from no more simulated trials (in this run: fewer).
    everything = 6 * int(rows_t[-1]["evaluations"])
    counts = (runs["trial"].trials, runs["parent_weakest_first"].trials)
    print(f"trials simulated of {everything}: trial order {counts[0]}, weakest first {counts[1]}")
    assert counts[1] <= counts[0] < everything


def test_parent_weakest_first_resumes_to_the_uninterrupted_run(tmp_path: Path) -> None:
    config = ordered_config("parent_weakest_first")
    reference = _counted_run(config, tmp_path / "reference")
    out = tmp_path / "run"
    first = _counted_run(config, out, stop_at=3)
    assert len(history(out)) == 3
    with np.load(out / "rep_00" / "checkpoint.npz") as data:
        assert data["trial_fitness"].shape == (10, 6)
    second = _counted_run(config, out, resume=True)
    assert without_wall(history(out)) == without_wall(history(tmp_path / "reference"))
    assert_identical_runs(tmp_path / "reference", out, replications=1)
    # The resumed generations ran their trials in the orders of the uninterrupted run.
    assert first.trials + second.trials == reference.trials
    resumed = [o for o in second.orders if o is not None]
    assert all((a == b).all() for a, b in zip(resumed, reference.orders[3:]))


def test_a_checkpoint_without_trial_fitness_resumes_in_trial_order_first(tmp_path: Path) -> None:
    """A checkpoint written before trial_order existed (no trial_fitness): the children of
    the parents it holds run their trials in trial order; the selection is the same."""
    config = ordered_config("parent_weakest_first")
    _counted_run(config, tmp_path / "reference")
    out = tmp_path / "run"
    _counted_run(config, out, stop_at=3)
    checkpoint = out / "rep_00" / "checkpoint.npz"
    rewrite_checkpoint(checkpoint, drop=("trial_fitness",))
    second = _counted_run(config, out, resume=True)
    given = [o for o in second.orders if o is not None]
    assert (given[0] == np.arange(6)).all()  # no parent's row known: trial order
    assert any((o != np.arange(6)).any() for o in given[1:])  # then the new parents' rows
    rows, ref = history(out), history(tmp_path / "reference")
    for name in _SELECTION_COLUMNS:
        assert [r[name] for r in rows] == [r[name] for r in ref], name
    for name in ("best_genomes.npy", "final_population.npy"):
        assert (out / "rep_00" / name).read_bytes() == (
            tmp_path / "reference" / "rep_00" / name
        ).read_bytes()


def _with_order(config: dict[str, Any], order: str, **evolution: int) -> dict[str, Any]:
    """``config`` with another ``evolution.trial_order`` (and other [evolution] keys)."""
    return {**config, "evolution": {**config["evolution"], "trial_order": order, **evolution}}


def _summary_orders(out: Path) -> list[str]:
    summary = json.loads((out / "summary.json").read_text())
    return [entry["trial_order"] for entry in summary["results"]]


def test_a_resume_may_change_the_trial_order_of_the_replications_still_to_start(
    tmp_path: Path,
) -> None:
    """Replication 0 in trial order, its checkpoint as versions before SCHEDULE_KEYS wrote
    it, then a resume that adds replication 1 with its parents' weakest trials first: each
    is, byte for byte, that replication of a run started with its order (mean and worst
    columns too), and the files say which order each ran."""
    from prehension_rs.config import run_digest

    two = {order: _with_order(ordered_config(order), order, replications=2) for order in TRIALS}
    for order, config in two.items():
        _counted_run(config, tmp_path / order)
    out = tmp_path / "run"
    _counted_run(_with_order(ordered_config("trial"), "trial", replications=1), out)
    checkpoint = out / "rep_00" / "checkpoint.npz"
    old_digest = run_digest((out / "config.toml").read_text(), with_schedule=True)
    rewrite_checkpoint(checkpoint, drop=("trial_order",), config_sha256=old_digest)
    assert open_run(out).replications == (0,)  # an old run reads as it did
    resumed = _counted_run(two["parent_weakest_first"], out, resume=True)
    assert open_run(out).replications == (0, 1)
    assert_identical_replications(out / "rep_00", tmp_path / "trial" / "rep_00")
    assert_identical_replications(out / "rep_01", tmp_path / "parent_weakest_first" / "rep_01")
    # The two orders do give replication 1 different files (so the test can tell them).
    ft, fw = (np.load(tmp_path / order / "rep_01" / "final_fitness.npy") for order in TRIALS)
    assert (ft != fw).any()
    assert any(o is not None and (o != np.arange(6)).any() for o in resumed.orders)
    # The saved config now schedules new replications weakest first; each replication's
    # order is in its checkpoint and in the summary.
    saved = Config((out / "config.toml").read_text()).get("evolution")
    assert (saved["trial_order"], saved["replications"]) == ("parent_weakest_first", 2)
    assert _summary_orders(out) == ["trial", "parent_weakest_first"]
    # The resume wrote the old checkpoint's order into it before it changed the config's:
    # a later resume still knows it.
    with np.load(out / "rep_00" / "checkpoint.npz") as data:
        assert str(data["trial_order"]) == "trial"
    _counted_run(two["parent_weakest_first"], out, resume=True)
    assert _summary_orders(out) == ["trial", "parent_weakest_first"]


def test_a_replication_keeps_the_trial_order_it_started_with(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    """Stopped part-way in trial order and resumed with weakest first: the replication
    goes on in trial order (no orders given), the uninterrupted trial-order run bit for bit,
    and the log says so."""
    config = ordered_config("trial")
    _counted_run(config, tmp_path / "reference")
    out = tmp_path / "run"
    _counted_run(config, out, stop_at=3)
    assert len(history(out)) == 3
    with caplog.at_level(logging.INFO, logger="prehension_rs.evolve"):
        second = _counted_run(_with_order(config, "parent_weakest_first"), out, resume=True)
    assert second.orders and all(o is None for o in second.orders)
    assert_identical_replications(out / "rep_00", tmp_path / "reference" / "rep_00")
    assert _summary_orders(out) == ["trial"]
    assert (
        "rep 00 keeps the trial order it started with (trial; the replications that start "
        "now: parent_weakest_first)" in caplog.text
    )


def test_a_checkpoint_that_predates_its_trial_order_ran_under_the_saved_configs(
    tmp_path: Path,
) -> None:
    """A checkpoint of a version before SCHEDULE_KEYS (no ``trial_order``, its digest taken
    with the order in it) resumes, in the order of the config saved beside it, whatever the
    resume asks for: the uninterrupted run bit for bit."""
    from prehension_rs.config import run_digest

    config = ordered_config("parent_weakest_first")
    _counted_run(config, tmp_path / "reference")
    out = tmp_path / "run"
    _counted_run(config, out, stop_at=3)
    checkpoint = out / "rep_00" / "checkpoint.npz"
    old_digest = run_digest((out / "config.toml").read_text(), with_schedule=True)
    with np.load(checkpoint) as data:
        assert old_digest != str(data["config_sha256"])  # the order was in the old digest
    rewrite_checkpoint(checkpoint, drop=("trial_order",), config_sha256=old_digest)
    resumed = _counted_run(_with_order(config, "trial"), out, resume=True)
    assert all(o is not None for o in resumed.orders)  # weakest first, as it started
    assert without_wall(history(out)) == without_wall(history(tmp_path / "reference"))
    for name in RESULT_FILES:
        assert (out / "rep_00" / name).read_bytes() == (
            tmp_path / "reference" / "rep_00" / name
        ).read_bytes(), name
    assert _summary_orders(out) == ["parent_weakest_first"]


def _as_written_before_trial_order(out: Path, *, whole_config: bool = False) -> None:
    """Make ``out`` look written by a version before ``evolution.trial_order`` existed (as
    ``results/paper`` was): no such key in its config.toml, none in its checkpoints, which
    are stamped with that config's digest (``whole_config``: with the digest of the whole
    config, as versions before ``run_digest`` stamped)."""
    from prehension_rs.config import config_digest, run_digest

    config = out / "config.toml"
    text = "".join(
        line
        for line in config.read_text().splitlines(keepends=True)
        if not line.startswith("trial_order")
    )
    config.write_text(text)
    stamp = config_digest(text) if whole_config else run_digest(text)
    for checkpoint in sorted(out.glob("rep_*/checkpoint.npz")):
        rewrite_checkpoint(checkpoint, drop=("trial_order",), config_sha256=stamp)


def test_an_order_typed_into_an_old_runs_config_is_refused(tmp_path: Path) -> None:
    """A checkpoint that records no order ran under the config saved beside it: typing
    another order into that config would make it seem to have run under that one, so the
    checkpoint no longer names the run (resume and reading both refuse); given with --set,
    the same change is a resume that keeps the replication's own order."""
    config = ordered_config("trial")
    _counted_run(config, tmp_path / "reference")
    out = tmp_path / "run"
    _counted_run(config, out, stop_at=3)
    _as_written_before_trial_order(out)
    assert open_run(out).trial_order(0) == "trial"  # the default, which it ran under
    saved = (out / "config.toml").read_text()
    (out / "config.toml").write_text(
        saved.replace("[evolution]\n", '[evolution]\ntrial_order = "parent_weakest_first"\n')
    )
    with pytest.raises(RunDirError, match="is not the config"):
        open_run(out)
    with pytest.raises(CheckpointError, match="was written with another config"):
        _counted_run(ordered_config("parent_weakest_first"), out, resume=True)
    (out / "config.toml").write_text(saved)
    resumed = _counted_run(ordered_config("parent_weakest_first"), out, resume=True)
    assert all(o is None for o in resumed.orders)  # trial order, as it started
    assert_identical_replications(out / "rep_00", tmp_path / "reference" / "rep_00")
    assert open_run(out).trial_order(0) == "trial"


def test_a_larger_budget_restamps_the_checkpoints_of_older_versions(tmp_path: Path) -> None:
    """A finished replication's checkpoint stamped with the whole config's digest (versions
    before run_digest) still names the run after a resume adds a replication (which rewrites
    the config): the resume restamps it first, with the order it ran under."""
    out = tmp_path / "run"
    _counted_run(ordered_config("trial", generations=2), out)
    _as_written_before_trial_order(out, whole_config=True)
    _counted_run(
        _with_order(ordered_config("trial", generations=2), "trial", replications=2),
        out,
        resume=True,
    )
    assert open_run(out).replications == (0, 1)
    with np.load(out / "rep_00" / "checkpoint.npz") as data:
        assert str(data["trial_order"]) == "trial"
    assert _summary_orders(out) == ["trial", "trial"]


def test_concurrent_replications_of_two_orders_are_each_their_own(tmp_path: Path) -> None:
    """Replication 0 stopped part-way in trial order, then resumed beside a new replication
    1 in weakest-first order (one batch per generation holds both): each is that
    replication of a run of its own order, byte for byte."""
    two = {order: _with_order(ordered_config(order), order, replications=2) for order in TRIALS}
    for order, config in two.items():
        _counted_run(config, tmp_path / order)
    out = tmp_path / "run"
    _counted_run(_with_order(ordered_config("trial"), "trial", replications=1), out, stop_at=3)
    resumed = _counted_run(two["parent_weakest_first"], out, resume=True, concurrent=2)
    assert_identical_replications(out / "rep_00", tmp_path / "trial" / "rep_00")
    assert_identical_replications(out / "rep_01", tmp_path / "parent_weakest_first" / "rep_01")
    # Batches of both after rep 1's generation 0 (8 new genomes each): rep 0's rows in
    # trial order, rep 1's in its parents' orders.
    mixed = [o for o in resumed.orders if o is not None and len(o) == 16]
    assert mixed and all((o[:8] == np.arange(6)).all() for o in mixed)
    assert any((o[8:] != np.arange(6)).any() for o in mixed)
    assert _summary_orders(out) == ["trial", "parent_weakest_first"]


def test_a_checkpoint_with_an_unknown_trial_order_is_refused(tmp_path: Path) -> None:
    config = ordered_config("trial", generations=3)
    out = tmp_path / "run"
    _counted_run(config, out, stop_at=2)
    checkpoint = out / "rep_00" / "checkpoint.npz"
    rewrite_checkpoint(checkpoint, trial_order="weakest")
    with pytest.raises(CheckpointError) as raised:
        _counted_run(config, out, resume=True)
    assert str(raised.value) == (
        f"checkpoint {str(checkpoint)!r} does not fit this run: its trial_order 'weakest' is "
        "none of trial, parent_weakest_first"
    )


def test_trial_order_defaults_to_trial_and_needs_early_stop_to_matter(tmp_path: Path) -> None:
    from prehension_rs.config import EvolutionSettings

    assert EvolutionSettings.from_config(Config().to_toml()).trial_order == "trial"
    assert 'trial_order = "trial"' in Config().to_toml()
    # The default keeps no per-trial fitness: its checkpoint is today's.
    _counted_run(ordered_config("trial", generations=2), tmp_path / "trial")
    with np.load(tmp_path / "trial" / "rep_00" / "checkpoint.npz") as data:
        assert "trial_fitness" not in data.files
    # Without early_stop the order has no effect: accepted, no orders, the same run.
    runs = {}
    for order in TRIALS:
        config = ordered_config(order, generations=2)
        config["evolution"]["early_stop"] = False
        runs[order] = _counted_run(config, tmp_path / f"plain_{order}")
        assert all(o is None for o in runs[order].orders)
    assert runs["trial"].trials == runs["parent_weakest_first"].trials
    a, b = (tmp_path / f"plain_{order}" for order in TRIALS)
    assert without_wall(history(a)) == without_wall(history(b))
    for name in RESULT_FILES:
        assert (a / "rep_00" / name).read_bytes() == (b / "rep_00" / name).read_bytes(), name


def test_a_bad_trial_order_is_one_line_naming_the_key_and_the_values(tmp_path: Path) -> None:
    config = ordered_config("weakest")
    with pytest.raises(ConfigError) as info:
        evolve(config, tmp_path / "run", progress=False)
    message = str(info.value)
    assert "\n" not in message
    assert "evolution.trial_order" in message
    assert "`trial`" in message and "`parent_weakest_first`" in message
    assert not (tmp_path / "run").exists()


def test_resume_needs_no_config_and_refuses_a_contradicting_key_by_name(tmp_path: Path) -> None:
    out = tmp_path / "run"
    evolve(tiny_config(generations=2), out, progress=False)
    saved = (out / "config.toml").read_text()
    # Nothing given: the saved config, as it is (not the paper's defaults).
    assert evolve(None, out, resume=True, progress=False)["complete"]
    # A key given again with its saved value is no contradiction.
    evolve({"trials": {"count": 2}}, out, resume=True, progress=False)
    with pytest.raises(ConfigError, match=r"trials\.steps: saved 40, now 41"):
        evolve({"trials": {"steps": 41}}, out, resume=True, progress=False)
    assert (out / "config.toml").read_text() == saved


def test_a_finished_run_extended_is_the_run_started_with_the_larger_budget(
    tmp_path: Path,
) -> None:
    from test_evolve import assert_identical_runs as identical

    evolve(tiny_config(generations=5, replications=2), tmp_path / "long", progress=False)
    short = tmp_path / "short"
    first = evolve(tiny_config(generations=3, replications=1), short, progress=False)
    assert first["complete"] and len(history(short)) == 3
    # More generations and one more replication, from the saved config alone.
    summary = evolve(None, short, resume=True, progress=False, generations=5, replications=2)
    assert summary["complete"] and summary["generations"] == 5
    identical(tmp_path / "long", short, replications=2)
    assert loads((short / "config.toml").read_text()) == loads(
        (tmp_path / "long" / "config.toml").read_text()
    )


def test_cli_resume_with_only_out_and_a_larger_generations(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = tmp_path / "tiny.toml"
    config.write_text(dumps(tiny_config(generations=2)))
    out = tmp_path / "run"
    assert main(["evolve", "--config", str(config), "--out", str(out), "--no-progress"]) == 0
    capsys.readouterr()
    assert (
        main(["evolve", "--out", str(out), "--resume", "--generations", "3", "--no-progress"]) == 0
    )
    assert "done: best fitness" in capsys.readouterr().out
    assert len(history(out)) == 3
    code = main(["evolve", "--out", str(out), "--resume", "--set", "evolution.seed=9"])
    assert code == 2
    err = capsys.readouterr().err
    assert "evolution.seed: saved 7, now 9" in err and len(err.strip().splitlines()) == 1
