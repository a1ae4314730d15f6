"""A run directory cannot be turned against its user: planted links and special files in
it are refused or removed, never followed, and no file outside it changes."""

from __future__ import annotations

import errno
import importlib
import os
import secrets
import signal
import stat
import subprocess
import sys
from pathlib import Path
from typing import IO, Optional

import pytest

from conftest import TESTS_DIR, one_error_line, tiny_config, without_wall
from prehension_rs import RunDirError, evolve
from prehension_rs._files import (
    _TEMPORARY,
    atomic_write,
    atomic_write_staged,
    atomic_write_text,
    remove_stale_temporaries,
)
from prehension_rs._toml import dumps
from prehension_rs.cli import main
from prehension_rs.evolve import read_history
from prehension_rs.run_dir import DirectoryLock

VICTIM_TEXT = b"precious data outside the run directory\n"


@pytest.fixture
def victim(tmp_path: Path) -> Path:
    """A file outside every run directory that no run may change."""
    path = tmp_path / "outside" / "victim.txt"
    path.parent.mkdir()
    path.write_bytes(VICTIM_TEXT)
    return path


def _evolve_argv(tmp_path: Path, out: Path, **evolution: int) -> list[str]:
    config = tmp_path / "tiny.toml"
    config.write_text(dumps(tiny_config(**evolution)))
    return ["evolve", "--config", str(config), "--out", str(out), "--no-progress"]


# --- the lock ----------------------------------------------------------------------------


@pytest.mark.parametrize("resume", [False, True])
def test_a_symlink_planted_as_the_lock_is_refused_and_its_target_untouched(
    tmp_path: Path, victim: Path, capsys: pytest.CaptureFixture[str], resume: bool
) -> None:
    out = tmp_path / "run"
    argv = _evolve_argv(tmp_path, out, generations=1)
    if resume:
        assert main(argv) == 0
        (out / ".lock").unlink()
    else:
        out.mkdir()
    (out / ".lock").symlink_to(victim)
    capsys.readouterr()
    assert main([*argv, "--resume"] if resume else argv) == 2
    one_error_line(capsys, repr(os.fspath(out / ".lock")), "is a symlink", str(victim))
    assert victim.read_bytes() == VICTIM_TEXT
    assert (out / ".lock").is_symlink()  # left for the user to look at


def test_a_dangling_lock_symlink_creates_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    out.mkdir()
    target = tmp_path / "elsewhere" / "created-by-the-run"
    target.parent.mkdir()
    (out / ".lock").symlink_to(target)
    assert main(_evolve_argv(tmp_path, out, generations=1)) == 2
    one_error_line(capsys, "is a symlink")
    assert not target.exists()


def test_a_hard_link_planted_as_the_lock_is_refused_and_its_target_untouched(
    tmp_path: Path, victim: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    out.mkdir()
    os.link(victim, out / ".lock")
    assert main(_evolve_argv(tmp_path, out, generations=1)) == 2
    one_error_line(capsys, "is a file with 2 hard links, not a lock file")
    assert victim.read_bytes() == VICTIM_TEXT


def _make_fifo(path: Path) -> None:
    os.mkfifo(path)


def _make_dir(path: Path) -> None:
    path.mkdir()


def _link_dev_full(path: Path) -> None:
    path.symlink_to("/dev/full")


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (_make_fifo, "is a FIFO, not a lock file"),
        (_make_dir, "Is a directory"),
        (_link_dev_full, "is a symlink (to '/dev/full')"),
    ],
)
def test_a_lock_that_is_not_a_regular_file_is_refused_in_one_line_naming_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], make: object, needle: str
) -> None:
    out = tmp_path / "run"
    out.mkdir()
    assert callable(make)
    make(out / ".lock")
    # In a child with a deadline: a lock opened the blocking way would hang on a FIFO.
    config = tmp_path / "tiny.toml"
    config.write_text(dumps(tiny_config(generations=1)))
    done = subprocess.run(
        [sys.executable, str(TESTS_DIR / "run_cli.py"), "evolve", "--config", str(config),
         "--out", str(out), "--no-progress"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("prehension-rs: error: "), done.stderr
    assert repr(os.fspath(out / ".lock")) in lines[0] and needle in lines[0], lines[0]
    assert not (out / "config.toml").exists()


def test_directory_lock_refuses_a_fifo_without_blocking(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / ".lock")
    with (
        pytest.raises(RunDirError, match="is a FIFO"),
        DirectoryLock(tmp_path / ".lock", what="run"),
    ):
        pass  # pragma: no cover


# --- temporary files ---------------------------------------------------------------------


def test_planted_temporary_file_symlinks_are_never_followed_on_resume(
    tmp_path: Path, victim: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    argv = _evolve_argv(tmp_path, out, generations=1)
    assert main(argv) == 0
    before = read_history(out / "rep_00" / "history.csv")
    # Each name atomic_write used to take in this process (its PID is predictable).
    planted = [
        out / f".summary.json.tmp{os.getpid()}",
        *(
            out / "rep_00" / f".{name}.tmp{os.getpid()}"
            for name in ("history.csv", "best_genomes.npy", "checkpoint.npz")
        ),
        out / "rep_00" / ".history.csv.tmp1-0123abcd",  # the current pattern too
    ]
    for link in planted:
        link.symlink_to(victim)
    capsys.readouterr()
    assert main([*argv, "--resume"]) == 0
    assert victim.read_bytes() == VICTIM_TEXT
    for link in planted:
        assert not os.path.lexists(link), link
    history = out / "rep_00" / "history.csv"
    assert not history.is_symlink() and stat.S_ISREG(history.lstat().st_mode)
    assert without_wall(read_history(history)) == without_wall(before)
    for name in ("best_genomes.npy", "checkpoint.npz"):
        assert stat.S_ISREG((out / "rep_00" / name).lstat().st_mode)


@pytest.mark.parametrize("state", ["empty", "stale-temporary"])
def test_a_replication_directory_planted_as_a_symlink_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], state: str
) -> None:
    """A ``rep_XX`` that links out of the run (a shared or downloaded run directory) is
    refused on resume: nothing is written into, or removed from, the linked directory."""
    out = tmp_path / "run"
    argv = _evolve_argv(tmp_path, out, generations=1, replications=2)
    assert main(argv) == 0
    outside = tmp_path / "outside_dir"
    outside.mkdir()
    if state == "stale-temporary":
        (outside / f".history.csv.tmp{os.getpid()}").write_bytes(VICTIM_TEXT)
    before = {p.name: p.read_bytes() for p in outside.iterdir()}
    for entry in (out / "rep_01").iterdir():
        entry.unlink()
    (out / "rep_01").rmdir()
    (out / "rep_01").symlink_to(outside, target_is_directory=True)
    capsys.readouterr()
    assert main([*argv, "--resume"]) == 2
    one_error_line(capsys, repr(os.fspath(out / "rep_01")), "is a symlink", str(outside))
    assert {p.name: p.read_bytes() for p in outside.iterdir()} == before


def test_atomic_write_never_writes_through_a_link_at_its_temporary_name(
    tmp_path: Path, victim: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "file.txt"
    # The name it would take, made guessable here, is already a link to the victim.
    monkeypatch.setattr(secrets, "token_hex", lambda n: "00" * n)
    (tmp_path / f".file.txt.tmp{os.getpid()}-{'00' * 8}").symlink_to(victim)
    with pytest.raises(OSError, match=r"file\.txt"):
        atomic_write_text(target, "new\n")
    assert victim.read_bytes() == VICTIM_TEXT
    assert not target.exists()


def test_temporary_names_are_unpredictable_and_recognised_as_stale(tmp_path: Path) -> None:
    seen: list[str] = []

    def write(handle: IO[bytes]) -> None:
        seen.extend(n for n in os.listdir(tmp_path) if n.startswith(".f.tmp"))

    atomic_write(tmp_path / "f", write)
    atomic_write(tmp_path / "f", write)
    assert len(seen) == 2 and seen[0] != seen[1], seen
    assert all(_TEMPORARY.match(name) for name in seen)
    assert all(name.startswith(f".f.tmp{os.getpid()}-") for name in seen)
    assert os.listdir(tmp_path) == ["f"]


def test_stale_temporaries_removal_unlinks_links_and_keeps_their_targets(
    tmp_path: Path, victim: Path
) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / ".history.csv.tmp123").symlink_to(victim)
    (run / ".history.csv.tmp123-abcdef").write_text("partial")
    (run / ".checkpoint.npz.tmp9-00ff").symlink_to(victim.parent)  # a link to a directory
    (run / ".x.tmp5").mkdir()  # a directory is never removed
    (run / "history.csv").write_text("kept")
    removed = remove_stale_temporaries([run])
    assert sorted(p.name for p in removed) == [
        ".checkpoint.npz.tmp9-00ff",
        ".history.csv.tmp123",
        ".history.csv.tmp123-abcdef",
    ]
    assert sorted(os.listdir(run)) == [".x.tmp5", "history.csv"]
    assert victim.read_bytes() == VICTIM_TEXT and victim.parent.is_dir()


# --- a run killed before its first checkpoint ---------------------------------------------

_SLOW_BACKEND_START = """
import sys, time
from pathlib import Path
from typing import IO
from prehension_rs import evolve
from prehension_rs._toml import loads

def slow(resolved, threads):
    print("starting", flush=True)
    time.sleep(600)  # a backend start-up (a Ray cluster) that is killed part-way

evolve(loads(Path(sys.argv[1]).read_text()), sys.argv[2], progress=False, backend=slow)
"""


def test_a_run_killed_during_its_backend_start_up_resumes(tmp_path: Path, reference: Path) -> None:
    out = tmp_path / "run"
    config = tmp_path / "tiny.toml"
    config.write_text(dumps(tiny_config(generations=2)))
    child = subprocess.Popen(
        [sys.executable, "-c", _SLOW_BACKEND_START, str(config), str(out)],
        stdout=subprocess.PIPE,
    )
    try:
        assert child.stdout is not None and child.stdout.readline() == b"starting\n"
        # The config was written first, under the lock: the run can be resumed from here.
        assert (out / "config.toml").is_file()
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    summary = evolve(config, out, resume=True, progress=False, threads=1)
    assert summary["results"][0]["complete"]
    assert without_wall(read_history(out / "rep_00" / "history.csv")) == without_wall(
        read_history(reference / "rep_00" / "history.csv")
    )


def test_a_backend_that_fails_to_start_leaves_a_fresh_out_dir_as_it_was(tmp_path: Path) -> None:
    def unreachable(resolved: str, threads: object) -> object:
        raise RunDirError("no cluster answers")

    out = tmp_path / "run"
    with pytest.raises(RunDirError, match="no cluster answers"):
        evolve(tiny_config(), out, progress=False, backend=unreachable)  # type: ignore[arg-type]
    assert not out.exists()
    out.mkdir()
    with pytest.raises(RunDirError, match="no cluster answers"):
        evolve(tiny_config(), out, progress=False, backend=unreachable)  # type: ignore[arg-type]
    assert "config.toml" not in os.listdir(out)


# --- outputs of figure and script: atomic, and never beside a directory -------------------

_WITH_FILE_SIZE_LIMIT = """
import resource, signal, sys
from prehension_rs.cli import main
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG
limit = int(sys.argv[1])
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
sys.exit(main(sys.argv[2:]))
"""


@pytest.mark.parametrize(
    ("argv", "limit"),
    [
        (["figure", "muscle", "--out", "{out}/muscle.png"], 4096),
        (["figure", "muscle", "--out", "{out}/muscle.svg"], 4096),
        (["script", "--set", "trials.count=2", "--csv", "{out}/ceiling.csv"], 100),
    ],
    ids=["figure-png", "figure-svg", "script-csv"],
)
def test_a_write_that_fails_part_way_leaves_no_partial_file(
    tmp_path: Path, argv: list[str], limit: int
) -> None:
    # A file size limit stands for a full disk: the write fails after ``limit`` bytes.
    out = tmp_path / "out"
    out.mkdir()
    done = subprocess.run(
        [sys.executable, "-c", _WITH_FILE_SIZE_LIMIT, str(limit),
         *(a.format(out=out) for a in argv)],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
        env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"},
    )  # fmt: skip
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "File too large" in lines[0], done.stderr
    assert os.listdir(out) == []  # no partial file, no temporary


def test_figure_out_naming_a_directory_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "figs"
    out.mkdir()
    assert main(["figure", "muscle", "--out", str(out)]) == 2
    one_error_line(capsys, f"--out {str(out)!r} is a directory", "muscle.png")
    assert os.listdir(tmp_path) == ["figs"] and os.listdir(out) == []


# --- outputs of the analysis commands: never written through a planted symlink -----------


def test_replay_and_behaviour_outputs_replace_planted_symlinks(
    tmp_path: Path, victim: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Every file ``replay`` and ``behaviour`` write (series, snapshots, GIF, glTF; CSV,
    PNG, SVG) replaces a symlink planted at its name (a shared figures directory): the
    link's target is never written through."""
    run = tmp_path / "run"
    assert main(_evolve_argv(tmp_path, run, generations=1)) == 0
    figs = tmp_path / "figs"
    figs.mkdir()
    names = [
        *(f"replay_r00_t00{s}" for s in ("_series.png", "_snapshots.png", ".gif", ".glb")),
        *(f"behaviour_r00.{s}" for s in ("csv", "png", "svg")),
    ]
    for name in names:
        (figs / name).symlink_to(victim)
    out = ["--out", str(figs)]
    assert main(["replay", str(run), "--trial", "0", "--every", "10", "--no-progress", *out]) == 0
    assert main(["behaviour", str(run), *out]) == 0
    capsys.readouterr()
    assert victim.read_bytes() == VICTIM_TEXT
    for name in names:
        path = figs / name
        assert stat.S_ISREG(path.lstat().st_mode) and path.stat().st_size > 0, name
    assert (figs / "replay_r00_t00.gif").read_bytes().startswith(b"GIF8")
    assert (figs / "behaviour_r00.csv").read_text().startswith("trial,object,")
    assert sorted(os.listdir(figs)) == sorted(names)  # no temporary left


@pytest.mark.parametrize(
    ("verb", "options", "simulates"),
    [
        (["plot"], [], None),
        (["replay"], ["--no-gif"], "prehension_rs.trial_choice.trial_rows"),
        (["behaviour"], [], "prehension_rs.behaviour.record_behaviour"),
        (["test", "positions"], [], "prehension_rs.analysis.position_test"),
        (["test", "positions"], ["--best", "1"], "prehension_rs.campaign.best_finished"),
        (["test", "objects"], [], "prehension_rs.analysis.object_test"),
    ],
    ids=["plot", "replay", "behaviour", "test-positions", "test-positions-best", "test-objects"],
)
def test_a_figs_directory_planted_as_a_symlink_is_refused(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    verb: list[str],
    options: list[str],
    simulates: Optional[str],
) -> None:
    """A run's ``figs`` that links out of it (a shared or downloaded run) is refused by
    every command that writes there by default, before it simulates anything (``simulates``,
    the command's first simulation, is never called): a file of the same name in the
    linked directory is never replaced. ``--out`` still writes."""
    run = tmp_path / "run"
    assert main(_evolve_argv(tmp_path, run, generations=1)) == 0
    outside = tmp_path / "outside_dir"
    outside.mkdir()
    names = ("fitness.png", "behaviour_r00.csv", "replay_r00_t00_series.png")
    for name in names:
        (outside / name).write_bytes(VICTIM_TEXT)
    (run / "figs").symlink_to(outside, target_is_directory=True)
    argv = [*verb, str(run), *options]
    capsys.readouterr()
    with monkeypatch.context() as patch:
        if simulates is not None:
            module, name = simulates.rsplit(".", 1)

            def never(*args: object, **kwargs: object) -> None:
                raise AssertionError(f"{simulates} ran before the figs directory was checked")

            patch.setattr(importlib.import_module(module), name, never)
        assert main(argv) == 2
    one_error_line(capsys, repr(os.fspath(run / "figs")), "is a symlink", "--out DIR")
    assert sorted(os.listdir(outside)) == sorted(names)
    assert all((outside / name).read_bytes() == VICTIM_TEXT for name in names)
    mine = tmp_path / "mine"
    assert main([*argv, "--out", str(mine)]) == 0
    assert os.listdir(mine)


def test_a_figs_file_is_refused_with_its_name(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "run"
    assert main(_evolve_argv(tmp_path, run, generations=1)) == 0
    (run / "figs").write_bytes(VICTIM_TEXT)
    capsys.readouterr()
    assert main(["replay", str(run), "--no-gif"]) == 2
    one_error_line(capsys, repr(os.fspath(run / "figs")), "is not a directory", "--out DIR")
    assert (run / "figs").read_bytes() == VICTIM_TEXT


def test_demo_refuses_a_planted_demo_symlink_before_it_evaluates(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """``demo`` writes to ``./demo`` when ``--out`` is not given: a ``demo`` symlink planted
    in the working directory (a cloned repository's, say) is refused before the champion is
    even loaded, and a file of the same name in the linked directory is kept."""
    outside = tmp_path / "outside_dir"
    outside.mkdir()
    (outside / "report.html").write_bytes(VICTIM_TEXT)
    work = tmp_path / "work"
    work.mkdir()
    (work / "demo").symlink_to(outside, target_is_directory=True)
    monkeypatch.chdir(work)

    def never() -> None:
        raise AssertionError("the champion was loaded before ./demo was checked")

    monkeypatch.setattr(importlib.import_module("prehension_rs.demo"), "champion", never)
    capsys.readouterr()
    assert main(["demo", "--no-gif"]) == 2
    one_error_line(capsys, "'demo' is a symlink", "--out DIR")
    assert os.listdir(outside) == ["report.html"]
    assert (outside / "report.html").read_bytes() == VICTIM_TEXT
    (work / "demo").unlink()
    (work / "demo").write_bytes(VICTIM_TEXT)
    assert main(["demo", "--no-gif"]) == 2
    one_error_line(capsys, "'demo' exists and is not a directory", "--out DIR")
    assert (work / "demo").read_bytes() == VICTIM_TEXT


def test_a_staged_write_that_fails_names_the_output_and_leaves_nothing(tmp_path: Path) -> None:
    """``atomic_write_staged`` (the GIF's writer takes only a file name): a full disk in the
    writer names the output file, not the staged one, and leaves no output, no temporary."""
    out = tmp_path / "replay.gif"

    def full_disk(staged: Path) -> None:
        staged.write_bytes(b"GIF8")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError, match="No space left") as caught:
        atomic_write_staged(out, full_disk)
    assert caught.value.filename == os.fspath(out)
    assert os.listdir(tmp_path) == []
    atomic_write_staged(out, lambda staged: staged.write_bytes(b"GIF89a"))
    assert out.read_bytes() == b"GIF89a" and os.listdir(tmp_path) == ["replay.gif"]
