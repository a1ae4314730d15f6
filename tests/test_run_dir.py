"""Issue 13, reliability of a run directory: one run per directory (a lock held for the
run's life), resumable from its first second, no stale temporary files. Each test is built
from the issue's reproducer and named after what it guards."""

from __future__ import annotations

import errno
import fcntl
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from conftest import TESTS_DIR, one_error_line, tiny_config, without_wall
from prehension_rs import (
    CheckpointError,
    Config,
    Evaluator,
    RunDirError,
    evolve,
)
from prehension_rs._files import remove_stale_temporaries
from prehension_rs._toml import dumps
from prehension_rs.cli import main
from prehension_rs.evolve import read_history

TINY = dumps(tiny_config())


# --- 1. one run per directory ------------------------------------------------------------

_HOLD_LOCK = """
import fcntl, os, sys, time
fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT)
fcntl.flock(fd, fcntl.LOCK_EX)
os.write(fd, b"%d\\n" % os.getpid())
print("locked", flush=True)
time.sleep(600)
"""


def test_a_second_evolve_on_one_out_is_refused_and_a_killed_holder_does_not_block_resume(
    tmp_path: Path, reference: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    config = tmp_path / "tiny.toml"
    config.write_text(dumps(tiny_config(generations=2)))
    argv = ["evolve", "--config", str(config), "--out", str(out), "--no-progress"]
    out.mkdir()
    # Another process holds the run's lock, as a running evolve does for its whole life.
    holder = subprocess.Popen(
        [sys.executable, "-c", _HOLD_LOCK, str(out / ".lock")], stdout=subprocess.PIPE
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline() == b"locked\n"
        assert main(argv) == 2
        line = one_error_line(capsys, "in use by another run", f"process {holder.pid}")
        assert "wait for it to end" in line
        assert main([*argv, "--resume"]) == 2  # nothing to resume yet, and locked
        one_error_line(capsys)
        assert not (out / "config.toml").exists()
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    # The kernel released the dead holder's lock: the directory is usable at once.
    assert main(argv) == 0
    assert without_wall(read_history(out / "rep_00" / "history.csv")) == without_wall(
        read_history(reference / "rep_00" / "history.csv")
    )
    # The lock is held only while a run runs: the next command may take it.
    assert main([*argv, "--resume"]) == 0


def test_the_lock_is_held_for_the_whole_run(tmp_path: Path) -> None:
    out = tmp_path / "run"
    seen: list[bool] = []

    def backend(resolved: str, threads: Any) -> Any:
        evaluator = Evaluator(resolved, 1)

        class Probe:
            n_params = evaluator.n_params

            def evaluate_trials(self, genes: Any) -> Any:
                fd = os.open(out / ".lock", os.O_RDWR)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    seen.append(False)
                except BlockingIOError:
                    seen.append(True)
                finally:
                    os.close(fd)
                return evaluator.evaluate_trials(genes)

        return Probe()

    evolve(tiny_config(generations=2), out, progress=False, backend=backend)
    assert seen == [True, True]
    with pytest.raises(RunDirError, match="already holds results"):
        evolve(tiny_config(generations=2), out, progress=False)


# --- 2. resumable from any instant --------------------------------------------------------


def _failing_backend(resolved: str, threads: Any) -> Any:
    class Broken:
        n_params = Evaluator(resolved, 1).n_params

        def evaluate_trials(self, genes: Any) -> Any:
            raise OSError(errno.ECONNRESET, "the cluster went away")

    return Broken()


def test_a_backend_error_in_generation_0_leaves_a_resumable_and_restartable_run(
    tmp_path: Path, reference: Path
) -> None:
    out = tmp_path / "run"
    with pytest.raises(OSError, match="went away"):
        evolve(tiny_config(generations=2), out, progress=False, backend=_failing_backend)
    assert (out / "config.toml").is_file() and (out / "rep_00").is_dir()
    assert not (out / "rep_00" / "checkpoint.npz").exists()
    # --resume starts replication 0 from generation 0 with the saved config ...
    summary = evolve(tiny_config(generations=2), out, resume=True, progress=False, threads=1)
    assert summary["complete"]
    assert without_wall(read_history(out / "rep_00" / "history.csv")) == without_wall(
        read_history(reference / "rep_00" / "history.csv")
    )
    # ... and a fresh start may reuse the directory, which holds no result.
    again = tmp_path / "again"
    with pytest.raises(OSError, match="went away"):
        evolve(tiny_config(generations=2, seed=8), again, progress=False, backend=_failing_backend)
    evolve(tiny_config(generations=2), again, progress=False, threads=1)
    assert (again / "config.toml").read_text() == (reference / "config.toml").read_text()


_STALLS = """
import sys, time
from prehension_rs import Evaluator, evolve
from prehension_rs._toml import loads

def stall(resolved, threads):
    class Stalled:
        n_params = Evaluator(resolved, 1).n_params
        def evaluate_trials(self, genes):
            print("evaluating", flush=True)
            time.sleep(600)
    return Stalled()

evolve(loads(open(sys.argv[1]).read()), sys.argv[2], progress=False, backend=stall)
"""


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_a_run_killed_in_generation_0_resumes_from_generation_0(
    tmp_path: Path, reference: Path, sig: int
) -> None:
    config = tmp_path / "tiny.toml"
    config.write_text(dumps(tiny_config(generations=2)))
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-c", _STALLS, str(config), str(out)],
        stdout=subprocess.PIPE,
        cwd=TESTS_DIR,
    )
    try:
        assert proc.stdout is not None and proc.stdout.readline() == b"evaluating\n"
    finally:
        proc.send_signal(sig)
        proc.wait()
    assert proc.returncode == -sig
    assert (out / "config.toml").is_file() and not (out / "rep_00" / "checkpoint.npz").exists()
    assert main(["evolve", "--config", str(config), "--out", str(out), "--no-progress",
                 "--threads", "1", "--resume"]) == 0  # fmt: skip
    assert without_wall(read_history(out / "rep_00" / "history.csv")) == without_wall(
        read_history(reference / "rep_00" / "history.csv")
    )


def test_a_replication_directory_without_a_checkpoint_is_not_results(tmp_path: Path) -> None:
    out = tmp_path / "run"
    (out / "rep_00").mkdir(parents=True)
    (out / "rep_01").mkdir()
    (out / "config.toml").write_text(Config(tiny_config(seed=99)).to_toml())
    evolve(tiny_config(generations=2), out, progress=False, threads=1)
    assert "seed = 7" in (out / "config.toml").read_text()
    # A history without its checkpoint is still refused: its checkpoint was lost.
    (out / "rep_00" / "checkpoint.npz").unlink()
    with pytest.raises(CheckpointError, match="missing"):
        evolve(tiny_config(generations=2), out, resume=True, progress=False)


def test_temporary_files_of_a_killed_write_are_removed_when_the_run_resumes(
    tmp_path: Path,
) -> None:
    out = tmp_path / "run"
    evolve(tiny_config(generations=2), out, progress=False, threads=1)
    stale = [out / ".summary.json.tmp12345", out / "rep_00" / ".checkpoint.npz.tmp999"]
    for path in stale:
        path.write_bytes(b"half a file")
    kept = out / "rep_00" / "notes.tmp1"  # not one of atomic_write's names
    kept.write_text("mine")
    evolve(tiny_config(generations=2), out, resume=True, progress=False)
    assert not any(path.exists() for path in stale)
    assert kept.read_text() == "mine"
    assert remove_stale_temporaries([out, out / "rep_00"]) == []
