"""The Ray backend: identical runs, a lost worker, version refusal, bad addresses, no Ray.

Tests that need Ray start one local instance for the module (``ray.init(num_cpus=2)``)
and are skipped when Ray is not installed; the others run everywhere.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import TESTS_DIR, tiny_config
from prehension_rs import ConfigError, Evaluator, GenomeError
from prehension_rs._toml import dumps
from prehension_rs.cli import main
from prehension_rs.evolve import evolve, read_history, resolve_run_config
from prehension_rs.ray_backend import (
    INSTALL_HINT,
    ChunkWorker,
    RayBackendError,
    RayEvaluator,
    WorkerMismatchError,
    _probe,
    check_worker_reports,
    chunk_bounds,
)

RUN_FILES = ("history.csv", "best_genomes.npy", "final_population.npy", "final_fitness.npy")


@pytest.fixture(scope="module")
def ray_session() -> Iterator[Any]:
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, logging_level="ERROR", log_to_driver=False)
    try:
        yield ray
    finally:
        ray.shutdown()


@pytest.fixture(scope="module")
def local_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("local") / "run"
    evolve(tiny_config(generations=3, replications=2), out, progress=False, threads=2)
    return out


def wait_for_free_cpus(ray: Any, cpus: float = 2, timeout_s: float = 30) -> None:
    # Killed actors hand their CPUs back asynchronously.
    deadline = time.monotonic() + timeout_s
    while ray.available_resources().get("CPU", 0) != cpus and time.monotonic() < deadline:
        time.sleep(0.05)
    assert ray.available_resources().get("CPU", 0) == cpus, ray.available_resources()


def history_without_wall(path: Path) -> list[str]:
    rows = path.read_text().splitlines()
    return [line.rsplit(",", 1)[0] for line in rows]  # wall_s is the last column


def assert_same_run(a: Path, b: Path, replications: int = 2) -> None:
    for rep in range(replications):
        da, db = a / f"rep_{rep:02d}", b / f"rep_{rep:02d}"
        assert history_without_wall(da / "history.csv") == history_without_wall(db / "history.csv")
        for name in RUN_FILES[1:]:
            left, right = np.load(da / name), np.load(db / name)
            assert left.dtype == right.dtype and left.shape == right.shape
            assert left.tobytes() == right.tobytes(), name  # bit-identical, NaN-safe


def run_ray_cli(
    config: dict[str, Any], out: Path, *extra: str, timeout: float = 120
) -> subprocess.CompletedProcess[str]:
    """``evolve --backend ray`` of ``config`` into ``out`` in a fresh process (Ray is per
    process), with no cluster address from the environment."""
    path = out.parent / "tiny.toml"
    path.write_text(dumps(config))
    argv = ["evolve", "--config", str(path), "--out", str(out), "--backend", "ray", *extra]
    return subprocess.run(
        [sys.executable, str(TESTS_DIR / "run_cli.py"), *argv],
        capture_output=True,
        text=True,
        timeout=timeout,
        env={**os.environ, "RAY_ADDRESS": ""},
    )


# --- pure parts (no Ray needed) ----------------------------------------------------------


def test_chunk_bounds_cover_the_range_in_order_in_proportion() -> None:
    assert chunk_bounds(80, [1, 1, 1]) == [(0, 27), (27, 54), (54, 80)]
    assert chunk_bounds(10, [2, 8]) == [(0, 2), (2, 10)]
    assert chunk_bounds(1, [1, 1]) == [(0, 1), (1, 1)]
    for n in range(0, 30):
        for weights in ([1], [3, 1], [1, 2, 3], [4] * 7):
            bounds = chunk_bounds(n, weights)
            assert bounds[0][0] == 0 and bounds[-1][1] == n
            assert all(b[1] == c[0] for b, c in zip(bounds, bounds[1:]))
    with pytest.raises(ValueError, match="positive"):
        chunk_bounds(3, [1, 0])


def test_worker_reports_of_another_version_or_config_are_refused() -> None:
    good = {"version": "1.0", "config_sha256": "abc", "host": "node7", "pid": 12}
    check_worker_reports([good, good], version="1.0", digest="abc")
    with pytest.raises(WorkerMismatchError, match=r"node7 .*'0\.9'.*'1\.0'"):
        check_worker_reports([good, {**good, "version": "0.9"}], version="1.0", digest="abc")
    with pytest.raises(WorkerMismatchError, match="resolves the config differently"):
        check_worker_reports([{**good, "config_sha256": "def"}], version="1.0", digest="abc")


def test_native_fitness_does_not_depend_on_grouping() -> None:
    # The premise of chunking: a genome's fitness is the same whatever shares its call.
    config = resolve_run_config(tiny_config())
    evaluator = Evaluator(config, 2)
    rng = np.random.default_rng(3)
    genes = rng.integers(0, 1 << 16, size=(9, evaluator.n_params), dtype=np.uint16)
    whole = evaluator.evaluate(genes)
    parts = [Evaluator(config, 1).evaluate(genes[a:b]) for a, b in chunk_bounds(9, [2, 3, 4])]
    assert np.concatenate(parts).tobytes() == whole.tobytes()
    assert evaluator.evaluate(genes[::-1])[::-1].tobytes() == whole.tobytes()


def test_without_ray_the_backend_says_how_to_install_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    config = tmp_path / "tiny.toml"
    config.write_text(dumps(tiny_config()))
    out = tmp_path / "run"
    assert main(["evolve", "--config", str(config), "--out", str(out), "--backend", "ray"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and INSTALL_HINT in err[0], err
    assert not out.exists()


def test_ray_options_are_refused_with_the_local_backend(tmp_path: Path) -> None:
    # The command line names its options (tests/test_run_dir_integrity.py); the API its
    # arguments.
    for address, actors in (("auto", None), (None, 2)):
        with pytest.raises(ConfigError, match=r"only used with backend 'ray', not 'local'"):
            evolve(tiny_config(), tmp_path / "run", progress=False, address=address, actors=actors)
        assert not (tmp_path / "run").exists()


# --- with a local Ray instance ----------------------------------------------------------


@pytest.mark.slow
def test_ray_run_is_bit_identical_to_the_local_run(
    ray_session: Any, local_run: Path, tmp_path: Path
) -> None:
    out = tmp_path / "ray"
    summary = evolve(
        tiny_config(generations=3, replications=2), out, progress=False, threads=1, backend="ray"
    )
    assert summary["complete"]
    assert_same_run(local_run, out)
    assert (out / "config.toml").read_text() == (local_run / "config.toml").read_text()
    wait_for_free_cpus(ray_session)  # the actors are gone with the run


@pytest.mark.slow
def test_concurrent_replications_on_ray_give_the_sequential_local_run(
    ray_session: Any, local_run: Path, tmp_path: Path
) -> None:
    # Both replications' genomes in one call per generation, split over two actors.
    out = tmp_path / "ray"
    summary = evolve(
        tiny_config(generations=3, replications=2),
        out,
        progress=False,
        threads=1,
        backend="ray",
        concurrent=2,
    )
    assert summary["complete"]
    assert_same_run(local_run, out)
    wait_for_free_cpus(ray_session)


@pytest.mark.slow
def test_chunking_gives_the_local_fitness_for_any_actor_layout(ray_session: Any) -> None:
    config = resolve_run_config(tiny_config())
    local = Evaluator(config, 2)
    genes = np.random.default_rng(5).integers(0, 1 << 16, size=(7, local.n_params), dtype=np.uint16)
    expected = local.evaluate(genes)
    trials = local.evaluate_trials(genes)
    for threads, actors in ((1, 2), (2, 1), (1, 1)):
        with RayEvaluator(config, threads, actors=actors) as remote:
            assert remote.actors == actors and remote.n_params == local.n_params
            assert remote.evaluate(genes).tobytes() == expected.tobytes()
            assert remote.evaluate(genes[:1]).tobytes() == expected[:1].tobytes()
            for n in (1, len(genes)):  # one genome; several, chunked over the actors
                got = remote.evaluate_trials(genes[:n])
                assert set(got) == set(trials)
                for key, value in trials.items():
                    want = np.asarray(value)[:n]
                    assert np.asarray(got[key]).dtype == want.dtype, key
                    assert np.asarray(got[key]).tobytes() == want.tobytes(), key


@pytest.mark.slow
def test_an_actor_lost_mid_generation_gives_the_identical_run(
    ray_session: Any, local_run: Path, tmp_path: Path
) -> None:
    crashed = tmp_path / "crashed"
    marker = str(crashed)

    def crash_once() -> None:
        # The first actor to get a chunk creates the marker and kills its own process
        # (os._exit) before evaluating it; that chunk must be re-run on a replacement actor.
        try:
            fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return
        os.close(fd)
        os._exit(1)

    # Defined here, so that Ray ships the classes by value to its worker processes.
    class CrashingWorker(ChunkWorker):
        def evaluate(self, genes: Any) -> Any:
            crash_once()
            return ChunkWorker.evaluate(self, genes)

        def evaluate_trials(self, genes: Any) -> Any:
            crash_once()
            return ChunkWorker.evaluate_trials(self, genes)

    class CrashingRayEvaluator(RayEvaluator):
        worker = CrashingWorker

    def crashing(resolved: str, threads: int | None) -> RayEvaluator:
        return CrashingRayEvaluator(resolved, 1)

    out = tmp_path / "ray"
    evolve(tiny_config(generations=3, replications=2), out, progress=False, backend=crashing)
    assert crashed.exists(), "no actor was killed"
    assert_same_run(local_run, out)
    # 10 + 8 + 8 evaluations: the re-run chunk is counted once.
    assert read_history(out / "rep_00" / "history.csv")[-1]["evaluations"] == 26


@pytest.mark.slow
def test_workers_of_another_version_are_refused(
    ray_session: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    import prehension_rs.ray_backend as backend

    # The driver pretends to be another release; the workers report the real one.
    monkeypatch.setattr(backend, "__version__", "0.0.0-other")
    with pytest.raises(WorkerMismatchError, match=r"runs prehension-rs '.*', the driver runs"):
        RayEvaluator(resolve_run_config(tiny_config()), 1)
    wait_for_free_cpus(ray_session)  # the refused actors are killed


@pytest.mark.slow
def test_the_cli_starts_its_own_ray_and_gives_the_local_run(
    local_run: Path, tmp_path: Path
) -> None:
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    proc = run_ray_cli(tiny_config(generations=3, replications=2), out, "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert_same_run(local_run, out)


# --- addresses that do not answer (a fresh process each: Ray is per process) -------------


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
    return port


@pytest.mark.slow
def test_an_address_where_nothing_listens_is_one_line_and_exit_2(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    out = tmp_path / "run"
    started = time.monotonic()
    proc = run_ray_cli(tiny_config(), out, "--address", f"127.0.0.1:{_free_port()}", timeout=60)
    assert time.monotonic() - started < 30
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "no Ray cluster answers at 127.0.0.1:" in lines[0], proc.stderr
    assert not out.exists()


@pytest.mark.slow
def test_an_address_that_accepts_but_never_answers_fails_in_bounded_time() -> None:
    pytest.importorskip("ray")
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(8)  # the kernel accepts connections; nobody speaks Ray
        port = silent.getsockname()[1]
        script = (
            "from prehension_rs.ray_backend import RayEvaluator, RayBackendError\n"
            "from prehension_rs import Config\n"
            "try:\n"
            f"    RayEvaluator(Config(), address='127.0.0.1:{port}',"
            " connect_timeout_s=3)\n"
            "except RayBackendError as exc:\n"
            "    print('refused:', exc)\n"
        )
        started = time.monotonic()
        proc = subprocess.run(
            [sys.executable, "-c", script],
            capture_output=True,
            text=True,
            timeout=60,
            env={**os.environ, "RAY_ADDRESS": ""},
        )
    assert time.monotonic() - started < 30
    assert "refused: Ray at 127.0.0.1:" in proc.stdout, (proc.stdout, proc.stderr)
    assert "did not answer within 3 s" in proc.stdout


def test_a_malformed_address_is_refused() -> None:
    with pytest.raises(RayBackendError, match="expected auto or HOST:PORT"):
        _probe("headnode", 1.0)


@pytest.mark.slow
def test_early_termination_on_ray_gives_the_local_run(ray_session: Any, tmp_path: Path) -> None:
    # evolution.early_stop on the actors: each chunk's genomes with their own bounds give the
    # local run bit for bit (history, best genomes, final population and fitness).
    config = tiny_config(generations=3, replications=2, early_stop=True)
    _ray_run_is_the_local_run(config, tmp_path)
    wait_for_free_cpus(ray_session)


def _ray_run_is_the_local_run(config: dict[str, Any], tmp_path: Path) -> Path:
    """Evolves ``config`` locally and on Ray (two concurrent replications on one-thread
    actors); asserts the two runs are the same bit for bit and returns the Ray run's dir."""
    local = tmp_path / "local"
    evolve(config, local, progress=False, threads=2)
    out = tmp_path / "ray"
    summary = evolve(config, out, progress=False, threads=1, backend="ray", concurrent=2)
    assert summary["complete"]
    assert_same_run(local, out)
    return out


@pytest.mark.slow
def test_bounded_chunks_on_ray_give_the_local_fitness_and_stops(ray_session: Any) -> None:
    config = resolve_run_config(tiny_config())
    local = Evaluator(config, 2)
    genes = np.random.default_rng(9).integers(0, 1 << 16, size=(5, local.n_params), dtype=np.uint16)
    plain = local.evaluate(genes)
    # Some genomes below their bound (stopped), some at it (never stopped).
    bounds = [float(plain[0]) + 0.01, float(plain[1]), float("-inf"), float(plain[3]) + 0.5, 0.0]
    want_trials = local.evaluate_trials(genes, bounds=bounds)
    assert want_trials["stopped"].any() and not want_trials["stopped"].all()
    with RayEvaluator(config, 1, actors=2) as remote:
        got = remote.evaluate_trials(genes, bounds=bounds)
        assert set(got) == set(want_trials)
        for key, value in want_trials.items():
            assert np.asarray(got[key]).tobytes() == np.asarray(value).tobytes(), key
        with pytest.raises(GenomeError, match="bounds must be a sequence of 5 floats"):
            remote.evaluate_trials(genes, bounds=bounds[:2])
    wait_for_free_cpus(ray_session)


@pytest.mark.slow
def test_ordered_chunks_on_ray_give_the_local_outcomes(ray_session: Any) -> None:
    # evaluate_trials(orders=...) on the actors: the orders are chunked like the genomes, so
    # each genome stops where the local evaluator stops it.
    config = resolve_run_config(
        {**tiny_config(), "trials": {**tiny_config()["trials"], "count": 4}}
    )
    local = Evaluator(config, 2)
    genes = np.random.default_rng(9).integers(0, 1 << 16, size=(5, local.n_params), dtype=np.uint16)
    plain = local.evaluate(genes)
    bounds = [float(plain[0]) + 0.01, float(plain[1]), float("-inf"), float(plain[3]) + 0.5, 0.0]
    orders = [[3, 2, 1, 0], [0, 1, 2, 3], [1, 0, 3, 2], [2, 3, 0, 1], [3, 1, 2, 0]]
    want = local.evaluate_trials(genes, bounds=bounds, orders=orders)
    with RayEvaluator(config, 1, actors=2) as remote:
        got = remote.evaluate_trials(genes, bounds=bounds, orders=np.array(orders))
        assert set(got) == set(want)
        for key, value in want.items():
            assert np.asarray(got[key]).tobytes() == np.asarray(value).tobytes(), key
        with pytest.raises(GenomeError, match="orders must be 5 rows of 4 trial indices"):
            remote.evaluate_trials(genes, bounds=bounds, orders=orders[:2])
        with pytest.raises(GenomeError, match="orders needs bounds"):
            remote.evaluate_trials(genes, orders=orders)
    wait_for_free_cpus(ray_session)


@pytest.mark.slow
def test_parent_weakest_first_on_ray_gives_the_local_run(ray_session: Any, tmp_path: Path) -> None:
    config = tiny_config(generations=3, replications=2, early_stop=True)
    config["trials"]["count"] = 4
    config["evolution"]["trial_order"] = "parent_weakest_first"  # type: ignore[assignment]
    out = _ray_run_is_the_local_run(config, tmp_path)
    with np.load(out / "rep_00" / "checkpoint.npz") as data:
        assert data["trial_fitness"].shape == (10, 4)
    wait_for_free_cpus(ray_session)
