"""Every input is bounded before it is read: crafted checkpoints, array headers that claim
more data than a file holds, special files and oversized files get one line of the
package's own error (exit 2 from the CLI), never a traceback, a hang or an allocation."""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import TESTS_DIR, one_error_line, tiny_config
from prehension_rs import CheckpointError, ConfigError, RunDirError, evolve, load_config
from prehension_rs._inputs import MAX_TEXT_BYTES, load_npy, load_npz
from prehension_rs._toml import dumps
from prehension_rs.cli import main
from prehension_rs.run_dir import COLUMN


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished run of tiny_config(generations=1)."""
    out = tmp_path_factory.mktemp("finished") / "run"
    evolve(tiny_config(generations=1), out, progress=False, threads=1)
    return out


@pytest.fixture
def run(finished: Path, tmp_path: Path) -> Path:
    """A copy of the finished run that a test may damage."""
    copy = tmp_path / "run"
    shutil.copytree(finished, copy)
    return copy


def _resume_argv(tmp_path: Path, out: Path) -> list[str]:
    config = tmp_path / "tiny.toml"
    config.write_text(dumps(tiny_config(generations=1)))
    return ["evolve", "--config", str(config), "--out", str(out), "--no-progress", "--resume"]


def _npy_header(shape: tuple[int, ...], dtype: str) -> bytes:
    """A .npy header (version 1.0, its magic string included) claiming ``shape``."""
    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buffer, {"descr": dtype, "fortran_order": False, "shape": shape}
    )
    return buffer.getvalue()


def _huge_npy() -> bytes:
    """A .npy file whose header claims 10**12 float64 values, followed by 16 bytes."""
    return _npy_header((10**12,), "<f8") + bytes(16)


# --- C1: a GA with no mutated copies ------------------------------------------------------


def test_one_copy_per_parent_is_refused_naming_the_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    argv = ["evolve", "--preset", "quick", "--out", str(out), "--no-progress"]
    for key, value in (("population", 2), ("parents", 2), ("copies_per_parent", 1)):
        argv += ["--set", f"evolution.{key}={value}"]
    assert main(argv) == 2
    one_error_line(capsys, "evolution.copies_per_parent = 1", "must be an integer >= 2")
    assert not out.exists()
    with pytest.raises(ConfigError, match="copies_per_parent"):
        load_config(
            "quick", None, ["evolution.population=2", "evolution.parents=2",
                            "evolution.copies_per_parent=1"],
        )  # fmt: skip


# --- C3: crafted checkpoints ---------------------------------------------------------------


def _rewrite(checkpoint: Path, **changes: Any) -> None:
    with np.load(checkpoint, allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    arrays.update(changes)
    np.savez(checkpoint, **arrays)


def _history_with_evaluations(value: float) -> Callable[[Path], None]:
    def craft(checkpoint: Path) -> None:
        with np.load(checkpoint, allow_pickle=False) as data:
            history = data["history"].copy()
        history[-1, COLUMN["evaluations"]] = value
        _rewrite(checkpoint, history=history)

    return craft


def _rng_state(text: str) -> Callable[[Path], None]:
    return lambda checkpoint: _rewrite(checkpoint, rng_state=np.array(text))


def _pcg64_state(value: object) -> str:
    return json.dumps(
        {
            "bit_generator": "PCG64",
            "state": {"state": value, "inc": 1},
            "has_uint32": 0,
            "uinteger": 0,
        }
    )


def _plain_npy(checkpoint: Path) -> None:
    with checkpoint.open("wb") as handle:
        np.save(handle, np.zeros(3))


def _huge_member(checkpoint: Path) -> None:
    with zipfile.ZipFile(checkpoint) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    members["population.npy"] = _huge_npy()
    with zipfile.ZipFile(checkpoint, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)


def _object_member(checkpoint: Path) -> None:
    with zipfile.ZipFile(checkpoint) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    members["fitness.npy"] = _npy_header((1,), "|O") + bytes(8)
    with zipfile.ZipFile(checkpoint, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)


@pytest.mark.parametrize(
    ("craft", "needle"),
    [
        (_history_with_evaluations(float("nan")), "evaluations column"),
        (_history_with_evaluations(float("inf")), "evaluations column"),
        (_history_with_evaluations(-1.0), "evaluations column"),
        (_rng_state("[" * 5000 + "]" * 5000), "rng_state is 10000 characters long"),
        (_rng_state("[" * 1500 + "]" * 1500), "rng_state is not JSON (RecursionError)"),
        (_rng_state('{"a":' * 200 + "0" + "}" * 200), "nested more than 3 levels deep"),
        (_rng_state(_pcg64_state(1 << 200)), "outside [0, 2**128)"),
        (_rng_state(_pcg64_state(-5)), "'state' = -5, outside [0, 2**128)"),
        (_rng_state(_pcg64_state(1.5)), "holds a float '1.5' at 'state'"),
        (_rng_state("[1, 2]"), "rng_state is not a JSON object"),
        (_plain_npy, "corrupted or truncated"),
        (_huge_member, "claims shape (1000000000000,) of float64"),
        (_object_member, "holds Python objects"),
    ],
    ids=[
        "evaluations-nan",
        "evaluations-inf",
        "evaluations-negative",
        "rng-long",
        "rng-deep",
        "rng-nested-object",
        "rng-huge",
        "rng-negative",
        "rng-float",
        "rng-not-object",
        "plain-npy",
        "huge-member",
        "object-member",
    ],
)
def test_a_crafted_checkpoint_is_one_line_and_exit_2(
    run: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    craft: Callable[[Path], None],
    needle: str,
) -> None:
    checkpoint = run / "rep_00" / "checkpoint.npz"
    craft(checkpoint)
    capsys.readouterr()
    assert main(_resume_argv(tmp_path, run)) == 2
    one_error_line(capsys, f"checkpoint {os.fspath(checkpoint)!r}", needle)


def test_a_checkpoint_that_is_a_fifo_is_refused_without_blocking(run: Path, tmp_path: Path) -> None:
    checkpoint = run / "rep_00" / "checkpoint.npz"
    checkpoint.unlink()
    os.mkfifo(checkpoint)
    done = subprocess.run(
        [sys.executable, str(TESTS_DIR / "run_cli.py"), *_resume_argv(tmp_path, run)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "is a FIFO, not a regular file" in lines[0], done.stderr


# --- C4: genome files whose header claims more than they hold --------------------------------


@pytest.mark.parametrize(
    "argv",
    [["replay", "{run}", "--replication", "0", "--no-gif"], ["test", "objects", "{run}"]],
    ids=["replay", "test"],
)
def test_best_genomes_with_a_huge_header_is_one_line(
    run: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    genomes = run / "rep_00" / "best_genomes.npy"
    genomes.write_bytes(_npy_header((10**12, 381), "<u2") + bytes(762))
    assert main([a.format(run=run) for a in argv] + ["--no-progress"]) == 2
    one_error_line(capsys, repr(os.fspath(genomes)), "claims shape (1000000000000, 381) of uint16")


def test_a_genome_file_with_a_huge_header_is_one_line(
    run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    genome = tmp_path / "g.npy"
    genome.write_bytes(_npy_header((10**12, 381), "<u2") + bytes(762))
    assert main(["replay", str(run), "--genome", str(genome), "--no-gif"]) == 2
    one_error_line(capsys, f"genome file {os.fspath(genome)!r}", "claims shape")


def test_a_fifo_as_genome_file_is_refused_without_blocking(run: Path, tmp_path: Path) -> None:
    genome = tmp_path / "g.npy"
    os.mkfifo(genome)
    done = subprocess.run(
        [sys.executable, str(TESTS_DIR / "run_cli.py"), "replay", str(run), "--genome",
         str(genome), "--no-gif"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and f"genome file {os.fspath(genome)!r} is a FIFO" in lines[0], lines


def test_array_loaders_check_headers_before_reading(tmp_path: Path) -> None:
    good = tmp_path / "good.npy"
    np.save(good, np.arange(6, dtype=np.uint16).reshape(2, 3))
    assert load_npy(good, what="genome file", error=RunDirError).tolist() == [[0, 1, 2], [3, 4, 5]]
    short = tmp_path / "short.npy"
    short.write_bytes(good.read_bytes()[:-1])  # one byte of data missing
    with pytest.raises(RunDirError, match=r"claims shape \(2, 3\) of uint16 \(12 bytes\)"):
        load_npy(short, what="genome file", error=RunDirError)
    archive = tmp_path / "a.npz"
    np.savez(archive, x=np.ones(3), y=np.zeros(2))
    names, arrays = load_npz(archive, ["x", "z"], what="checkpoint", error=CheckpointError)
    assert names == ["x", "y"] and list(arrays) == ["x"] and arrays["x"].tolist() == [1, 1, 1]


# --- C9: every file read is bounded ---------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "needle"),
    [
        ("/dev/zero", "is a character device, not a regular file"),
        ("fifo", "is a FIFO, not a regular file"),
        ("dir", "is a directory, not a regular file"),
        ("big.toml", f"more than the {MAX_TEXT_BYTES} bytes allowed"),
    ],
)
def test_a_config_file_that_cannot_be_bounded_is_one_line(
    tmp_path: Path, name: str, needle: str
) -> None:
    path = Path(name) if name.startswith("/") else tmp_path / name
    if name == "fifo":
        os.mkfifo(path)
    elif name == "dir":
        path.mkdir()
    elif name == "big.toml":
        with path.open("wb") as handle:
            handle.truncate(MAX_TEXT_BYTES + 1)  # sparse: no disk space used
    for argv in (
        ["config", "--config", str(path)],
        ["study", str(path), "--out", str(tmp_path / "study")],
    ):
        done = subprocess.run(
            [sys.executable, str(TESTS_DIR / "run_cli.py"), *argv],
            capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        assert done.returncode == 2, done.stderr
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1, done.stderr
        assert repr(os.fspath(path)) in lines[0] and needle in lines[0], lines[0]


def test_run_files_that_cannot_be_bounded_are_one_line(
    run: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    history = run / "rep_00" / "history.csv"
    with history.open("ab") as handle:
        handle.truncate(MAX_TEXT_BYTES + 1)  # sparse: no disk space used
    assert main(["plot", str(run)]) == 2
    one_error_line(capsys, repr(os.fspath(history)), f"more than the {MAX_TEXT_BYTES} bytes")
    config = run / "config.toml"
    config.unlink()
    with config.open("wb") as handle:
        handle.truncate(MAX_TEXT_BYTES + 1)
    assert main(["plot", str(run)]) == 2
    one_error_line(capsys, repr(os.fspath(config)), "bytes allowed")


# --- U3: seeds past the TOML integer range ---------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["config", "--set", "evolution.seed=18446744073709551615"],
        ["evolve", "--preset", "quick", "--seed", "18446744073709551615", "--out", "{out}"],
        ["evolve", "--preset", "quick", "--seed", str(2**63), "--out", "{out}"],
    ],
    ids=["config", "evolve-2**64-1", "evolve-2**63"],
)
def test_a_seed_past_2_63_is_refused_naming_the_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    out = tmp_path / "run"
    assert main([a.format(out=out) for a in argv]) == 2
    one_error_line(capsys, "evolution.seed = ", f"must be an integer in [0, {2**63 - 1}]")
    assert not out.exists()


def test_the_largest_toml_seed_is_accepted(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["config", "--set", f"evolution.seed={2**63 - 1}"]) == 0
    assert f"seed = {2**63 - 1}\n" in capsys.readouterr().out


# --- the muscle's strength (U5) ------------------------------------------------------------


@pytest.mark.parametrize("value", ["nan", "inf", "-300", "0"])
def test_figure_muscle_refuses_a_t_max_that_is_not_a_finite_positive_number(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], value: str
) -> None:
    out = tmp_path / "muscle.png"
    assert main(["figure", "muscle", f"--t-max={value}", "--out", str(out)]) == 2
    one_error_line(capsys, "--t-max", "must be a finite number > 0")
    assert not out.exists()


@pytest.mark.parametrize("t_max", [float("nan"), float("inf"), -300.0, 0.0])
def test_hill_muscle_force_refuses_a_t_max_that_is_not_a_finite_positive_number(
    t_max: float,
) -> None:
    from prehension_rs import hill_muscle_force

    with pytest.raises(ConfigError, match=r"t_max = .*: must be a finite number > 0"):
        hill_muscle_force(1.0, 2.5, 0.0, np.array([300.0, t_max]))
    assert hill_muscle_force(1.0, 2.5, 0.0, 300.0) > 0.0


@pytest.mark.parametrize("at", [0, 1, 2])
@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_hill_muscle_force_refuses_an_input_that_is_not_finite(at: int, bad: float) -> None:
    from prehension_rs import hill_muscle_force

    inputs = [np.array([1.0, 1.0]), np.array([2.5, 2.5]), np.array([0.0, 0.0])]
    inputs[at][1] = bad
    name = ["activation", "length", "velocity"][at]
    with pytest.raises(ConfigError, match=rf"^{name} = -?(NaN|inf): must be a finite number$"):
        hill_muscle_force(*inputs, 300.0)


@pytest.mark.parametrize("at", [0, 1, 2, 3])
@pytest.mark.parametrize("bad", ["a", [1.0, "x"], object()])
def test_hill_muscle_force_names_an_input_that_is_not_numbers(at: int, bad: object) -> None:
    from prehension_rs import hill_muscle_force

    inputs: list[object] = [1.0, 2.5, 0.0, 300.0]
    inputs[at] = bad
    name = ["activation", "length", "velocity", "t_max"][at]
    with pytest.raises(ConfigError, match=rf"^{name}: must be a number or an array of numbers \("):
        hill_muscle_force(*inputs)  # type: ignore[arg-type]


def test_hill_muscle_force_refuses_a_force_that_overflows() -> None:
    from prehension_rs import hill_muscle_force

    with pytest.raises(ConfigError, match="the force overflows a 64-bit float"):
        hill_muscle_force(1.0, 1e200, 1e200, 1e300)


# --- a run's config.toml against its checkpoints (U2) ----------------------------------


@pytest.mark.parametrize(
    "edit",
    [
        lambda text: "",
        lambda text: text[: len(text) // 2].rsplit("\n", 1)[0] + "\n",
        lambda text: text.replace("count = 2", "count = 6"),
    ],
    ids=["emptied", "truncated", "edited"],
)
def test_analysis_refuses_a_config_that_is_not_the_checkpoints(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], edit: Callable[[str], str]
) -> None:
    out = tmp_path / "run"
    evolve(tiny_config(generations=1), out, progress=False)
    config = out / "config.toml"
    assert main(["table", str(out), "--threads", "1"]) == 0
    capsys.readouterr()
    config.write_text(edit(config.read_text()))
    for argv in (["replay", str(out), "--trial", "5", "--no-gif"], ["table", str(out)]):
        assert main(argv) == 2
        one_error_line(capsys, "is not the config", "checkpoint.npz")
    assert not (out / "figs").exists()


# --- nesting (C7) ----------------------------------------------------------------------------

_DEEP_ARRAY = "[" * 600 + "]" * 600


@pytest.mark.parametrize(
    "text",
    [
        f"x = {_DEEP_ARRAY}\n",
        "x = " + "{a=" * 600 + "1" + "}" * 600 + "\n",
        "[" + ".".join(["a"] * 3000) + "]\nx = 1\n",
    ],
    ids=["array", "inline-table", "dotted-table"],
)
def test_a_config_file_nested_too_deep_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str
) -> None:
    path = tmp_path / "deep.toml"
    path.write_text(text)
    assert main(["config", "--config", str(path)]) == 2
    one_error_line(capsys, str(path), "nested deeper than 32 levels")


def test_a_set_value_nested_too_deep_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["config", "--set", f"trials.count={_DEEP_ARRAY}"]) == 2
    one_error_line(capsys, "--set trials.count", "nested deeper than 32 levels")


def test_a_study_file_nested_too_deep_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "study.toml"
    path.write_text(f'[study]\nname = "x"\n[conditions.a]\nx = {_DEEP_ARRAY}\n')
    assert main(["study", str(path), "--out", str(tmp_path / "out")]) == 2
    one_error_line(capsys, "study file", "nested deeper than 32 levels")
    assert not (tmp_path / "out").exists()


def test_a_mapping_nested_too_deep_is_a_config_error() -> None:
    doc: dict[str, Any] = {}
    inner = doc
    for _ in range(3000):
        inner["a"] = {}
        inner = inner["a"]
    with pytest.raises(ConfigError, match="nested deeper than 32 levels"):
        load_config("paper", doc)


def test_a_config_as_deep_as_allowed_still_parses() -> None:
    """32 levels parse (the bound refuses only what is deeper); the key is then unknown."""
    nested = "[" * 30 + "1" + "]" * 30  # the document, the key, then 30 arrays: 32 levels
    with pytest.raises(ConfigError, match="unknown") as excinfo:
        load_config("paper", f"[trials]\nxyz = {nested}\n")
    assert "nested" not in str(excinfo.value)
