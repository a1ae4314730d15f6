"""A fuzz test over a run directory's files: each file a run writes (config, summary,
history, genomes, checkpoint, final population) is truncated, has bytes flipped or junk
appended, or is replaced by a symlink out of the run, a FIFO, a directory or an array header
that claims a huge shape; then every command that reads it runs. Each ends with exit 0, or
with exit 2 and one ``prehension-rs: error:`` line; never a traceback, a hang or a change to
any file outside the run directory."""

from __future__ import annotations

import hashlib
import io
import os
import random
import shutil
import signal
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from conftest import tiny_config
from prehension_rs import evolve
from prehension_rs.cli import main

#: The files of a finished run, and the commands that read each one.
FILES = {
    "config.toml": ("resume", "replay", "plot", "table"),
    "summary.json": ("resume", "table"),
    "rep_00/history.csv": ("resume", "replay", "plot", "table"),
    "rep_00/best_genomes.npy": ("resume", "replay", "table"),
    "rep_00/checkpoint.npz": ("resume",),
    "rep_00/final_population.npy": ("resume", "from"),
    "rep_00/final_fitness.npy": ("resume",),
}

SEED = 20261222


def _argv(command: str, run: Path, out: Path) -> list[str]:
    return {
        "resume": ["evolve", "--out", str(run), "--resume", "--no-progress"],
        "replay": ["replay", str(run), "--no-gif"],
        "plot": ["plot", str(run)],
        "table": ["table", str(run)],
        "from": ["evolve", "--from", str(run), "--out", str(out), "--no-progress",
                 "--set", "evolution.generations=1"],
    }[command]  # fmt: skip


def _huge_npy_header() -> bytes:
    buffer = io.BytesIO()
    header = {"descr": "<u2", "fortran_order": False, "shape": (10**12, 381)}
    np.lib.format.write_array_header_1_0(buffer, header)
    return buffer.getvalue() + bytes(64)


def _mutations(data: bytes, rng: random.Random) -> Iterator[tuple[str, object]]:
    """(name, new content) pairs: bytes, or "symlink", "fifo", "dir" for a special file."""
    yield "empty", b""
    yield "truncated-half", data[: len(data) // 2]
    yield "truncated-last-byte", data[:-1]
    for k in range(3):
        flipped = bytearray(data)
        for _ in range(1 + k * 4):
            i = rng.randrange(len(flipped))
            flipped[i] ^= 1 << rng.randrange(8)
        yield f"flipped-{k}", bytes(flipped)
    yield "junk-appended", data + bytes(rng.randrange(256) for _ in range(64))
    yield "huge-npy-header", _huge_npy_header()
    yield "symlink", "symlink"
    yield "fifo", "fifo"
    yield "dir", "dir"


def _cases() -> list[tuple[str, str, str]]:
    """(file, mutation, command): every mutation of every file, with each command that
    reads the file (the byte flips at positions fixed by SEED)."""
    names = [name for name, _ in _mutations(b"x" * 8, random.Random(0))]
    return [(f, m, c) for f, commands in FILES.items() for m in names for c in commands]


CASES = _cases()


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("fuzz") / "run"
    evolve(tiny_config(generations=2), out, progress=False, threads=1)
    return out


def _tree_digest(root: Path, skip: Path) -> dict[str, str]:
    """SHA-256 of every file under ``root`` but those under ``skip`` (symlinks as their
    target's name)."""
    out = {}
    for path in sorted(root.rglob("*")):
        if path == skip or skip in path.parents:
            continue
        if path.is_symlink():
            out[str(path)] = "-> " + os.readlink(path)
        elif path.is_file():
            out[str(path)] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


def _alarm(signum: int, frame: object) -> None:
    raise TimeoutError("a command blocked for 60 s")


def _plant(path: Path, content: object, victim: Path) -> None:
    if path.is_dir():
        shutil.rmtree(path)
    else:
        path.unlink()
    if content == "symlink":
        path.symlink_to(victim)
    elif content == "fifo":
        os.mkfifo(path)
    elif content == "dir":
        path.mkdir()
    else:
        assert isinstance(content, bytes)
        path.write_bytes(content)


@pytest.mark.parametrize(("name", "mutation", "command"), CASES, ids=["-".join(c) for c in CASES])
def test_a_damaged_run_file_is_exit_0_or_one_line_and_exit_2(
    finished: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    name: str,
    mutation: str,
    command: str,
) -> None:
    run = tmp_path / "run"
    shutil.copytree(finished, run)
    victim = tmp_path / "outside" / "victim.bin"
    victim.parent.mkdir()
    victim.write_bytes(b"not the run's\n" * 64)
    target = run / name
    rng = random.Random(f"{SEED}-{name}")
    content = dict(_mutations(target.read_bytes(), rng))[mutation]
    _plant(target, content, victim)
    before = _tree_digest(tmp_path, run)
    capsys.readouterr()
    previous: Callable[..., object] | int | None = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(60)
    try:
        code = main(_argv(command, run, tmp_path / "from_out"))
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    err = capsys.readouterr().err
    assert "Traceback" not in err and "panicked" not in err, err
    errors = [line for line in err.splitlines() if line.startswith("prehension-rs: error:")]
    assert code in (0, 2), err
    if code == 2:
        assert len(errors) == 1 and err.rstrip().endswith(errors[0]), err
    else:
        assert not errors, err
    after = _tree_digest(tmp_path, run)
    changed = {k for k in before if before[k] != after.get(k)}
    assert not changed, changed
    assert victim.read_bytes() == b"not the run's\n" * 64
