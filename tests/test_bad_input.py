"""Issue 13, bad input: one line and exit 2 from the CLI, one of the package's exceptions
from Python, for every input the issue found (and their siblings), and sizes checked
before anything is allocated. Each test is built from the issue's reproducer and named
after what it guards."""

from __future__ import annotations

import errno
import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import TESTS_DIR, one_error_line, tiny_config
from prehension_rs import (
    CheckpointError,
    ConfigError,
    Evaluator,
    GAError,
    GenomeError,
    PrehensionError,
    RunDirError,
    TruncationGA,
    evolve,
    hill_muscle_force,
    load_config,
    model_info,
)
from prehension_rs._files import atomic_write
from prehension_rs._toml import dumps
from prehension_rs.cli import main

TINY = dumps(tiny_config())


# --- 4. sizes are checked before copying ---------------------------------------------------


def test_a_population_too_large_to_copy_is_a_genome_error_naming_its_size() -> None:
    evaluator = Evaluator(TINY, threads=1)
    huge = np.broadcast_to(np.zeros(evaluator.n_params, np.uint16), (10**9, evaluator.n_params))
    for call in (evaluator.evaluate, evaluator.evaluate_trials, evaluator.decode):
        with pytest.raises(GenomeError, match=r"shape \(1000000000, 381\).* holds 381000000000"):
            call(huge)
    params = np.broadcast_to(np.zeros(evaluator.n_params), (10**8, evaluator.n_params))
    with pytest.raises(GenomeError, match="2 GiB"):
        evaluator.evaluate(params)
    with pytest.raises(GenomeError, match="2 GiB"):
        evaluator.evaluate_trials(huge, bounds=[0.0])


def test_a_muscle_force_too_large_to_build_is_a_genome_error() -> None:
    column = np.broadcast_to(np.zeros((1, 1)), (10**5, 1))
    row = np.broadcast_to(np.zeros((1, 1)), (1, 10**5))
    with pytest.raises(GenomeError, match=r"broadcast result of shape \(100000, 100000\)"):
        hill_muscle_force(column, row, 0.0, 300.0)
    with pytest.raises(GenomeError, match="activation"):
        hill_muscle_force(np.broadcast_to(0.0, (10**9,)), 2.5, 0.0, 300.0)


def test_what_a_call_builds_is_bounded_like_its_input() -> None:
    """C6: genes under the 2 GiB input bound whose float64 parameters (8 bytes each) or
    trial outcomes would exceed 2 GiB are refused before anything is built, not aborted."""
    evaluator = Evaluator(TINY, threads=1)
    p = evaluator.n_params
    genes = np.broadcast_to(np.zeros(p, np.uint16), (2_818_220, p))  # 2.0 GiB of uint16
    with pytest.raises(GenomeError, match=r"float64 parameters of shape \(2818220, 381\) holds"):
        evaluator.decode(genes)
    for call in (evaluator.evaluate, evaluator.evaluate_trials):
        with pytest.raises(GenomeError, match=r"float64 parameters of a population .* 8\.0 GiB"):
            call(genes)
    with pytest.raises(GenomeError, match="trial outcomes of a population of shape"):
        evaluator.evaluate_conditions([TINY] * 20_000, np.zeros((3000, p), np.uint16))
    # Under the bounds a call still works.
    assert evaluator.decode(np.zeros((2, p), np.uint16)).shape == (2, p)


# --- 5. the package's own errors, one line from the CLI ------------------------------------


def test_evaluator_arguments_raise_the_packages_errors() -> None:
    evaluator = Evaluator(TINY, threads=1)
    genome = np.zeros(evaluator.n_params, np.uint16)
    with pytest.raises(GenomeError, match=r"trial = 1180591620717411303424: must be in \[0, 2\)"):
        evaluator.record(genome, 2**70)
    with pytest.raises(GenomeError, match=r"trial = 0\.5 \(a float\)"):
        evaluator.record(genome, 0.5)  # type: ignore[arg-type]
    assert evaluator.record(genome, np.int64(1))["time_s"].shape == (40,)
    for repeats in (0, -1, 2**70, 1.5):
        with pytest.raises(GenomeError, match="repeats"):
            evaluator.bench(genome[None, :], repeats)  # type: ignore[arg-type]
    for threads in (1.5, "2", 2**70, 10**11, -(2**70)):
        with pytest.raises(ConfigError, match="threads"):
            Evaluator(TINY, threads=threads)  # type: ignore[arg-type]
    assert Evaluator(TINY, threads=np.int64(1)).threads == 1
    with pytest.raises(GenomeError, match="bounds must be a sequence of 1 floats"):
        evaluator.evaluate_trials(genome[None, :], bounds="high")  # type: ignore[arg-type]


def test_api_arguments_of_the_wrong_type_raise_the_packages_errors(tmp_path: Path) -> None:
    """U10: wrong types are the package's own errors, never a TypeError or ValueError."""
    for bad, kind in ((None, "None"), (123, "an int"), (b"[trials]", "a bytes"), (1.5, "a float")):
        with pytest.raises(ConfigError, match=rf"config must be TOML text .* got {kind}$"):
            Evaluator(bad)  # type: ignore[arg-type]
        with pytest.raises(ConfigError, match="config must be TOML text"):
            model_info(bad)  # type: ignore[arg-type]
    evaluator = Evaluator(TINY, threads=1)
    genes = np.zeros((1, evaluator.n_params), np.uint16)
    with pytest.raises(ConfigError, match=r"configs must be a list of configs .* got a str"):
        evaluator.evaluate_conditions("str", genes)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"configs\[1\]: .*trials"):
        evaluator.evaluate_conditions([TINY, "[trials]\ncount = -1\n"], genes)
    with pytest.raises(ConfigError, match=r"threads = True \(a bool\)"):
        Evaluator(TINY, threads=True)  # type: ignore[arg-type]
    with pytest.raises(GenomeError, match=r"trial = True \(a bool\)"):
        evaluator.record(genes[0], True)  # type: ignore[arg-type]
    with pytest.raises(RunDirError, match=r"--out must be a path .* got None"):
        evolve(TINY, None)  # type: ignore[arg-type]
    rng = np.random.default_rng(0)
    with pytest.raises(GAError, match="population"):
        TruncationGA(8, population=10, parents=3, copies_per_parent=3, mutation_rate=0.1, rng=rng)
    with pytest.raises(GAError, match="n_params must be an integer, got 'x'"):
        TruncationGA("x", population=4, parents=2, copies_per_parent=2, mutation_rate=0.1, rng=rng)  # type: ignore[arg-type]
    with pytest.raises(GAError, match=r"rng must be a numpy\.random\.Generator"):
        TruncationGA(8, population=4, parents=2, copies_per_parent=2, mutation_rate=0.1, rng=0)  # type: ignore[arg-type]
    ga = TruncationGA(8, population=4, parents=2, copies_per_parent=2, mutation_rate=0.1, rng=rng)
    ga.ask()
    with pytest.raises(GAError, match="finite"):
        ga.tell([np.nan] * 4)


def test_a_config_given_as_a_path_a_mapping_or_with_numpy_values_is_read(tmp_path: Path) -> None:
    """U10 and issue 24: a Path is read from the file (as the README says), a mapping is a
    config too, and numpy scalars are numbers like Python's."""
    path = tmp_path / "config.toml"
    path.write_text(TINY)
    assert Evaluator(path, threads=1).n_trials == Evaluator(TINY, threads=1).n_trials
    assert model_info({"trials": {"count": np.int64(3)}})["n_trials"] == 3
    assert load_config("paper", {"trials": {"count": np.int64(3)}}).get("trials.count") == 3
    same = {"network": {"weight_range": np.float64(5.0)}, "trials": {"count": np.int32(2)}}
    assert load_config("paper", same) == load_config(
        "paper", "[network]\nweight_range = 5.0\n[trials]\ncount = 2\n"
    )


def test_threads_are_bounded_by_4_per_cpu_and_1024(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ConfigError) as caught:
        Evaluator(TINY, threads=10**6)
    bound = r"\[1, (\d+)\] \(at most 4 per CPU, (\d+) here, and 1024\)"
    found = re.search(bound, str(caught.value))
    assert found, caught.value
    most, cpus = int(found.group(1)), int(found.group(2))
    assert most == min(4 * cpus, 1024) and 1 <= cpus <= (os.cpu_count() or 1)
    assert Evaluator(TINY, threads=most).threads == most
    refused = rf"threads = {most + 1}: must be an integer in \[1, {most}\]"
    with pytest.raises(ConfigError, match=refused):
        Evaluator(TINY, threads=most + 1)
    for threads in ("100000000000", "10000"):
        # Refused by the option as it is parsed: no pool of that many threads is started.
        assert main(["bench", "--threads", threads, "--genomes", "1"]) == 2
        one_error_line(capsys, "--threads: must be", f"got {threads}", "at most 4 per CPU")


@pytest.mark.parametrize(
    ("threads", "actors"), [(100_000_000_000, None), (1.5, None), (None, 0), (None, 2**40)]
)
def test_ray_threads_and_actors_are_bounded_before_ray_is_asked(
    threads: Any, actors: Any, tmp_path: Path
) -> None:
    # Checked before Ray is imported or contacted: no cluster could place such actors.
    with pytest.raises(ConfigError, match=r"must be an integer in \[1, \d+\]"):
        evolve(TINY, tmp_path / "x", backend="ray", threads=threads, actors=actors)
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    ("files", "argv", "needles"),
    [
        ({"bad.toml": b"[trials]\ncount = 2 # \xff\xfe\n"},
         ["config", "--config", "{tmp}/bad.toml"],
         ("bad.toml", "not UTF-8", "0xff at offset 21")),
        ({}, ["config", "--set", "trials.steps=1979-05-27"],
         ("trials.steps", "date", "1979-05-27")),
        ({}, ["evolve", "--out", "{tmp}/x", "--set", "trials.steps=07:32:00"], ("trials.steps",)),
        ({}, ["figure", "muscle", "--out", "{tmp}/m.xyz"], ("'.xyz'", ".png", ".svg")),
        ({}, ["evolve", "--out", ""], ("--out", "empty")),
        ({}, ["plot", "", "--out", "{tmp}/x"], ("RUN_DIR", "empty")),
        ({}, ["figure", "muscle", "--out", ""], ("--out", "empty")),
        ({}, ["bench", "--genomes", "1000000000000"], ("--genomes", "<= 1000000")),
        ({}, ["config", "--set", "trials.grasp_weight=1e308"], ("trials.grasp_weight", "1000000")),
        ({}, ["config", "--set", "evolution.parents=4611686018427387905",
              "--set", "evolution.copies_per_parent=4", "--set", "evolution.population=4"],
         ("evolution.population", "parents * copies_per_parent")),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_and_exit_2(
    files: dict[str, bytes],
    argv: list[str],
    needles: tuple[str, ...],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    one_error_line(capsys, *needles)
    assert not (tmp_path / "x").exists() and not (tmp_path / "m.xyz").exists()


def test_figure_muscle_says_the_file_it_wrote(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["figure", "muscle", "--out", "noext"]) == 0
    assert capsys.readouterr().out.strip() == "wrote noext.png"
    assert (tmp_path / "noext.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["figure", "muscle", "--out", "m.svg"]) == 0
    assert b"<svg" in (tmp_path / "m.svg").read_bytes()[:400]


def test_a_dangling_symlink_out_names_its_missing_target(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    link = tmp_path / "runs"
    link.symlink_to(tmp_path / "gone")
    assert main(["evolve", "--out", str(link), "--preset", "quick"]) == 2
    one_error_line(capsys, "is a symlink to", "gone", "which does not exist")


# --- 5. and 6. analysis of a damaged or live run -------------------------------------------


@pytest.fixture
def run_copy(reference: Path, tmp_path: Path) -> Path:
    """A copy of the reference run extended to 2 replications, the second with no history
    yet."""
    out = tmp_path / "run"
    for path in reference.rglob("*"):
        if path.is_file():
            target = out / path.relative_to(reference)
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(path.read_bytes())
    config = out / "config.toml"  # as a resume with --replications 2 writes it
    config.write_text(config.read_text().replace("replications = 1", "replications = 2"))
    (out / "rep_01").mkdir()
    return out


def test_plot_of_a_live_run_plots_what_exists_and_names_what_is_missing(
    run_copy: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plot", str(run_copy), "--out", str(tmp_path / "figs")]) == 0
    out = capsys.readouterr().out
    assert "plotted replications 0; not plotted (no generation in history.csv yet): 1" in out
    assert (tmp_path / "figs" / "fitness.png").is_file()


def test_damaged_run_files_are_one_line(
    run_copy: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    history = run_copy / "rep_00" / "history.csv"
    good_history = history.read_text()
    history.write_text("alpha,beta\n1,2\n")
    assert main(["plot", str(run_copy)]) == 2
    one_error_line(capsys, "lacks the columns generation, best, mean, worst (has: alpha, beta)")
    history.write_text(good_history)

    genomes = run_copy / "rep_00" / "best_genomes.npy"
    for content in (b"", None):
        if content is None:
            np.save(genomes, np.zeros((0, 381), np.uint16))
        else:
            genomes.write_bytes(content)
        assert main(["replay", str(run_copy), "--replication", "0", "--no-gif"]) == 2
        one_error_line(capsys, "best_genomes.npy")
    archive = tmp_path / "g.npz"
    np.savez(archive, g=np.zeros(381, np.uint16))
    assert main(["replay", str(run_copy), "--genome", str(archive)]) == 2
    one_error_line(capsys, "an .npz archive")

    config = run_copy / "config.toml"
    config.write_bytes(config.read_bytes() + b"\n# \xc3\x28\n")
    assert main(["plot", str(run_copy)]) == 2
    one_error_line(capsys, "config.toml", "not UTF-8")
    assert main(["evolve", "--config", str(config), "--out", str(tmp_path / "x")]) == 2
    one_error_line(capsys, "not UTF-8")


@pytest.mark.parametrize(
    ("key", "value", "needle"),
    [
        ("format", np.array("one"), "'format' is a <U3 array of shape (), not an integer"),
        ("replication", np.array([0, 1]), "'replication' is an int64 array of shape (2,)"),
        ("generation", np.array(1.5), "'generation'"),
        ("config_sha256", np.array(3), "'config_sha256'"),
        ("rng_state", np.array(["{}", "{}"]), "'rng_state'"),
        ("rng_state", np.array("[1]"), "does not fit this run"),
        ("fitness", np.array(["a"] * 10), "inconsistent"),
        ("history", np.full((2, 5), "x"), "inconsistent"),
    ],
)
def test_a_crafted_checkpoint_is_a_checkpoint_error(
    reference: Path, tmp_path: Path, key: str, value: Any, needle: str,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    out = tmp_path / "run"
    (out / "rep_00").mkdir(parents=True)
    (out / "config.toml").write_bytes((reference / "config.toml").read_bytes())
    with np.load(reference / "rep_00" / "checkpoint.npz") as data:
        arrays = {k: data[k] for k in data.files}
    arrays[key] = value
    np.savez(out / "rep_00" / "checkpoint.npz", **arrays)
    with pytest.raises(CheckpointError, match="checkpoint") as caught:
        evolve(tiny_config(generations=2), out, resume=True, progress=False)
    assert needle in str(caught.value)
    tiny = tmp_path / "tiny.toml"
    tiny.write_text(dumps(tiny_config(generations=2)))
    assert main(["evolve", "--config", str(tiny), "--out", str(out), "--resume"]) == 2
    one_error_line(capsys, needle)


# --- 8. smaller ones ------------------------------------------------------------------------


def test_a_full_disk_names_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    def full(handle: Any) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    target = tmp_path / "checkpoint.npz"
    with pytest.raises(OSError, match="No space left") as caught:
        atomic_write(target, full)
    assert caught.value.filename == str(target) and caught.value.errno == errno.ENOSPC
    assert list(tmp_path.iterdir()) == []  # no temporary file left
    # A figure written on a full disk: savefig's OSError has no file name of its own.
    import matplotlib.figure

    def no_space(self: Any, *args: Any, **kwargs: Any) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(matplotlib.figure.Figure, "savefig", no_space)
        assert main(["figure", "muscle", "--out", str(tmp_path / "m.png")]) == 2
    one_error_line(capsys, f"'{tmp_path / 'm.png'}'", "No space left on device")


def test_a_str_path_to_load_config_says_to_pass_a_path(tmp_path: Path) -> None:
    path = tmp_path / "my.toml"
    path.write_text("[trials]\ncount = 2\n")
    with pytest.raises(ConfigError, match=r"pass a path: pathlib.Path\("):
        load_config("paper", str(path))
    with pytest.raises(ConfigError, match=r"pathlib.Path\('runs/missing.toml'\)"):
        evolve("runs/missing.toml", tmp_path / "x", progress=False)
    assert not (tmp_path / "x").exists()
    assert load_config("paper", path).get("trials.count") == 2
    assert load_config("paper", "[trials]\ncount = 2\n").get("trials.count") == 2


# --- standard output that cannot be written (U11) --------------------------------------------


def _cli_to_dev_full(argv: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    with open("/dev/full", "w") as full:
        return subprocess.run(
            [sys.executable, str(TESTS_DIR / "run_cli.py"), *argv],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            cwd=cwd,
            timeout=300,
        )


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs Linux's /dev/full")
@pytest.mark.parametrize("argv", [["config"], ["info"]])
def test_a_full_standard_output_is_one_line_naming_it(tmp_path: Path, argv: list[str]) -> None:
    done = _cli_to_dev_full(argv, tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr == (
        "prehension-rs: error: cannot write to standard output: No space left on device\n"
    )


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs Linux's /dev/full")
def test_evolve_with_a_full_standard_output_says_its_results_are_saved(tmp_path: Path) -> None:
    config = tmp_path / "tiny.toml"
    config.write_text(dumps(tiny_config(generations=1)))
    argv = ["evolve", "--config", str(config), "--out", "run", "--no-progress"]
    done = _cli_to_dev_full(argv, tmp_path)
    assert done.returncode == 2, done.stderr
    last = done.stderr.strip().splitlines()[-1]
    assert last == (
        "prehension-rs: error: cannot write to standard output: No space left on device; "
        "the run's results are saved in run"
    )
    assert "Traceback" not in done.stderr and "Exception ignored" not in done.stderr
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["complete"] is True


def test_a_failing_standard_output_in_process_is_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    class Broken(io.StringIO):
        def write(self, text: str) -> int:
            raise OSError(errno.EPIPE, os.strerror(errno.EPIPE))

    monkeypatch.setattr(sys, "stdout", Broken())
    assert main(["config"]) == 2
    assert isinstance(sys.stdout, Broken)  # restored after the command
    one_error_line(capsys, "cannot write to standard output: Broken pipe")


@pytest.mark.parametrize(
    ("call", "said"),
    [
        (lambda: evolve(TINY, 7), "--out must be a path (a str or os.PathLike), got an int"),
        (lambda: load_config("paper", ["x"]), "got a list"),
        (lambda: Evaluator(TINY, threads=1).evaluate({}), "got a dict"),
        (
            lambda: TruncationGA(
                4, population=4, parents=2, copies_per_parent=2, mutation_rate=0.1, rng=3
            ),
            "rng must be a numpy.random.Generator, got an int",
        ),
        (lambda: dumps({"a": {"b": object()}}), "cannot write an object as TOML"),
    ],
)
def test_a_refused_arguments_type_is_named_with_its_article(call: Any, said: str) -> None:
    """Both layers name a refused argument's type the way a sentence says it ("an int",
    "a str", "None"), from one helper each (``errors.a_kind``, ``args::a_kind``)."""
    with pytest.raises((PrehensionError, TypeError), match=re.escape(said)) as caught:
        call()
    assert " a int" not in str(caught.value) and " a object" not in str(caught.value)
