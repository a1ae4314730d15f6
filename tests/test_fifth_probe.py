"""The fifth hostile-input probe (2026-12-25): a `--set` that said more than one value, a
checkpoint whose history `evolve --resume` would have written out again, replication
directories moved between runs, standard streams closed or full, a history's fields not
numbers or not consistent with each other, and API calls given what they cannot use. One
line and exit 2 from the CLI; one of the package's exceptions from Python."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import copy_run, edit_history_line, one_error_line, set_field, tiny_config
from prehension_rs import CheckpointError, Config, ConfigError, GAError, RunDirError, evolve
from prehension_rs.analysis import trial_kind
from prehension_rs.behaviour.geometry import trial_geometry
from prehension_rs.campaign import best_finished
from prehension_rs.cli import main
from prehension_rs.config import config_digest, load_config, merge, run_digest
from prehension_rs.ga import TruncationGA, make_rng, mutate
from prehension_rs.run_dir import open_run, read_history
from prehension_rs.run_dir.history import COLUMN
from prehension_rs.run_dir.layout import rep_dir_name

# --- one --set, one value --------------------------------------------------------------------


@pytest.mark.parametrize(
    "item",
    [
        "trials.count=3\ntrials.steps=5",
        "trials.count=3\n[evolution]\nseed=77",
        "evolution.generations=7\nevolution.population=1",
    ],
)
def test_a_set_value_that_says_more_than_one_value_is_refused(
    item: str, capsys: pytest.CaptureFixture[str]
) -> None:
    key = item.split("=")[0]
    with pytest.raises(ConfigError, match=rf"--set {key}: the value must be one TOML value"):
        load_config("quick", None, [item])
    assert main(["config", "--set", item]) == 2
    one_error_line(capsys, "must be one TOML value")


def test_a_set_value_with_a_comment_or_an_inline_table_is_still_one_value() -> None:
    config = load_config(None, None, ["trials.count=3 # three", "evolution.seed = 7"])
    assert (config.get("trials.count"), config.get("evolution.seed")) == (3, 7)
    config = load_config(None, None, ["hand={ max_velocity_rad_s = 0.3, compliant = true }"])
    assert config.get("hand.max_velocity_rad_s") == 0.3


# --- a checkpoint's history, checked before a resume writes it out --------------------------


@pytest.mark.parametrize(
    ("column", "value", "said"),
    [
        ("best", np.nan, "best = nan, not a finite number"),
        ("best", 7.0, "best is 7.0, where evolve writes [0, 1]"),
        ("evaluations", 1e300, "evaluations is 1e+300"),
        ("generation", 5.0, "generations are not 0, 1, 2"),
    ],
)
def test_a_resume_refuses_a_checkpoint_whose_history_evolve_does_not_write(
    column: str,
    value: float,
    said: str,
    reference: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    run = copy_run(reference, tmp_path)
    path = run / "rep_00" / "checkpoint.npz"
    with np.load(path) as loaded:
        arrays = {key: loaded[key] for key in loaded.files}
    arrays["history"][1, COLUMN[column]] = value
    np.savez(path, **arrays)  # type: ignore[arg-type]
    history = (run / "rep_00" / "history.csv").read_text()
    with pytest.raises(CheckpointError, match="is inconsistent") as caught:
        evolve(tiny_config(generations=3), run, resume=True, progress=False, threads=1)
    assert said in str(caught.value)
    assert (run / "rep_00" / "history.csv").read_text() == history  # not written out again
    argv = ["evolve", "--out", str(run), "--resume", "--generations", "3", "--threads", "1"]
    assert main([*argv, "--no-progress"]) == 2
    one_error_line(capsys, said)


# --- replication directories of another run, or moved ---------------------------------------


def test_a_replication_directory_moved_to_another_index_is_refused(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = copy_run(reference, tmp_path)
    (run / "rep_00").rename(run / "rep_01")
    config = run / "config.toml"  # a run of 2 replications, so that rep_01 is within it
    config.write_text(config.read_text().replace("replications = 1", "replications = 2"))
    with pytest.raises(RunDirError, match=r"belongs to replication 0, not 1"):
        open_run(run)
    assert main(["table", str(run), "--threads", "1"]) == 2
    one_error_line(capsys, "moved or copied between runs")


def test_a_replication_directory_beyond_the_runs_replications_is_refused(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = copy_run(reference, tmp_path)
    shutil.copytree(run / "rep_00", run / "rep_05")
    (run / "rep_05" / "checkpoint.npz").unlink()  # nothing to tell its replication by
    with pytest.raises(RunDirError, match=r"rep_05' is beyond the run's 1 replications"):
        open_run(run)
    assert main(["plot", str(run)]) == 2
    one_error_line(capsys, "evolution.replications")
    # --set does not make room for it: the run wrote 1 replication.
    with pytest.raises(RunDirError, match="beyond the run's 1 replications"):
        open_run(run, ["evolution.replications=8"])


# --- standard streams closed or full ---------------------------------------------------------


def _cli(shell: str) -> subprocess.CompletedProcess[str]:
    """``python -m prehension_rs`` under ``sh -c`` with the redirections of ``shell``."""
    command = f'"{sys.executable}" -m prehension_rs {shell}'
    return subprocess.run(["sh", "-c", command], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("argv", ["info", "config", "config --doc"])
def test_a_closed_standard_output_is_one_line_not_a_traceback(argv: str) -> None:
    done = _cli(f"{argv} >&-")
    assert done.returncode == 2, done.stderr
    assert (
        done.stderr.strip() == "prehension-rs: error: cannot write to standard output: it is closed"
    )


def test_a_closed_standard_error_does_not_stop_the_command() -> None:
    done = _cli("info 2>&-")
    assert done.returncode == 0 and done.stdout.strip(), done
    done = _cli("table /no/such/run 2>&-")
    assert (done.returncode, done.stdout) == (2, "")  # the error line is lost, not misplaced


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
@pytest.mark.parametrize("argv", ["--version", "--help", "evolve --help"])
def test_help_that_cannot_be_written_is_an_error(argv: str) -> None:
    done = _cli(f"{argv} > /dev/full")
    assert done.returncode == 2
    assert "prehension-rs: error: cannot write to standard output" in done.stderr
    assert _cli(f"{argv} > /dev/null").returncode == 0


# --- a history's fields: numbers, and consistent with each other ----------------------------


@pytest.mark.parametrize(
    ("edit", "said"),
    [
        (set_field("best", "abc"), "line 3: best is 'abc', not a number"),
        (set_field("best", "0x1"), "line 3: best is '0x1', not a number"),
        (lambda f: f.pop(), "line 3 has fewer fields than its header"),
        (lambda f: f.append("1"), "line 3 has more fields than its header"),
        (set_field("mean", "0.99"), "line 3: mean is 0.99, where evolve writes at most best"),
        (set_field("worst", "0.99"), "line 3: worst is 0.99"),
        (set_field("wall_s", "-5"), "line 3: wall_s is -5.0"),
        (set_field("evaluations", "1"), "line 3: evaluations is 1, where"),
        (set_field("evaluations", "15.5"), "evaluations is 15.5, where a run of 10 genomes a "),
        (set_field("best_min_distance_m", "-1"), "line 3: best_min_distance_m is -1.0"),
    ],
)
def test_a_history_field_that_evolve_does_not_write_is_named_with_its_line(
    edit: Any, said: str, reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = copy_run(reference, tmp_path)
    edit_history_line(run, 3, edit)
    with pytest.raises(RunDirError) as caught:
        open_run(run).history(0)
    assert said in str(caught.value)
    assert main(["table", str(run), "--threads", "1"]) == 2
    one_error_line(capsys, said)


def test_read_history_takes_a_path_only() -> None:
    with pytest.raises(RunDirError, match="history must be a path"):
        read_history(5)  # type: ignore[arg-type]


# --- the API: what each call can use --------------------------------------------------------


@pytest.mark.parametrize("trial", [-1, 2, 99, "a", 1.0, True])
def test_a_trial_outside_the_config_is_refused_not_counted_from_the_end(trial: Any) -> None:
    config = Config(tiny_config())  # 2 trials
    with pytest.raises(ConfigError, match=r"trial must be an integer in \[0, 1\]"):
        trial_kind(config.to_dict(), trial)
    with pytest.raises(ConfigError, match=r"trial must be an integer in \[0, 1\]"):
        trial_geometry(config, trial)
    assert trial_kind(config.to_dict(), np.int64(1)) == "cylinder"


def _ga(copies: int = 2) -> TruncationGA:
    rng = np.random.default_rng(0)
    return TruncationGA(
        8, population=2 * copies, parents=2, copies_per_parent=copies, mutation_rate=0.1, rng=rng
    )


@pytest.mark.parametrize(
    ("call", "said"),
    [
        (lambda: _ga(copies=1), "copies_per_parent must be >= 2"),
        (lambda: mutate(np.zeros(4), 0.1, np.random.default_rng(0)), "got a float64 array"),
        (lambda: mutate(np.full(4, 70000), 0.1, np.random.default_rng(0)), "[0, 65535]"),
        (lambda: mutate(np.zeros(4, np.uint16), 2.0, np.random.default_rng(0)), "rate must"),
        (lambda: mutate(np.zeros(4, np.uint16), np.nan, np.random.default_rng(0)), "rate must"),
        (lambda: mutate(np.zeros(4, np.uint16), 0.1, 3), "rng must be a numpy"),
        (lambda: _ga().trial_orders(-1), "n_trials must be in [1, 100000]"),
        (lambda: _ga().trial_orders(10**12), "n_trials must be in [1, 100000]"),
        (lambda: _ga().trial_orders("a"), "n_trials must be an integer"),
        (lambda: make_rng(-1, 0), "seed must be an integer >= 0"),
        (lambda: make_rng(0, 1.5), "replication must be an integer >= 0"),
    ],
)
def test_ga_calls_given_what_they_cannot_use_are_ga_errors(call: Any, said: str) -> None:
    with pytest.raises(GAError) as caught:
        call()
    assert said in str(caught.value)


def test_mutate_of_valid_genes_is_unchanged() -> None:
    """The checks read the genes; the draws and the bits are those of before."""
    genes = np.arange(40, dtype=np.uint16).reshape(4, 10)
    out = mutate(genes, 0.2, np.random.default_rng(5))
    rng = np.random.default_rng(5)
    replace = rng.random((4, 10, 16)) < 0.2
    mask = (replace * (1 << np.arange(16, dtype=np.uint16))).sum(axis=-1, dtype=np.uint16)
    fresh = rng.integers(0, 1 << 16, size=(4, 10), dtype=np.uint16)
    np.testing.assert_array_equal(out, (genes & ~mask) | (fresh & mask))
    np.testing.assert_array_equal(mutate(genes.astype(np.int64), 0.0, rng), genes)


@pytest.mark.parametrize(
    ("call", "error", "said"),
    [
        (lambda: config_digest(5), ConfigError, "config_toml must be TOML text"),
        (lambda: run_digest(5), ConfigError, "config_toml must be TOML text"),
        (lambda: config_digest("[a"), ConfigError, "config_toml is not valid TOML"),
        (lambda: merge(5, {}), ConfigError, "merge: base must be a mapping"),
        (lambda: merge({}, 6), ConfigError, "merge: overlay must be a mapping"),
        (lambda: rep_dir_name("a"), RunDirError, "a replication is an integer >= 0"),
        (lambda: rep_dir_name(-1), RunDirError, "got -1"),
    ],
)
def test_helpers_of_the_api_raise_the_packages_errors(
    call: Any, error: type[Exception], said: str
) -> None:
    with pytest.raises(error) as caught:
        call()
    assert said in str(caught.value)


@pytest.mark.parametrize("n", [0, -1, 1.5, True])
def test_best_finished_needs_a_count(n: Any, reference: Path) -> None:
    with pytest.raises(ConfigError, match="an integer >= 1"):
        best_finished(open_run(reference), n)


# --- options that shape nothing ---------------------------------------------------------------


@pytest.mark.parametrize(
    ("option", "value"), [("--every", ["3"]), ("--out", ["elsewhere"]), ("--no-gif", [])]
)
def test_script_refuses_the_replay_options_without_a_replay(
    option: str,
    value: list[str],
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import prehension_rs._native as native

    def tripped(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("the scripted trials ran before the options were checked")

    monkeypatch.setattr(native, "run_ceiling", tripped)
    assert main(["script", "--preset", "quick", option, *value]) == 2
    one_error_line(capsys, f"{option} is only used with --trial I")


# --- a resume checks every replication before any work ----------------------------------------


def test_a_resume_checks_every_replication_before_the_first_generation(tmp_path: Path) -> None:
    run = tmp_path / "run"
    evolve(tiny_config(generations=2, replications=2), run, progress=False, threads=1)
    path = run / "rep_01" / "checkpoint.npz"
    good = path.read_bytes()
    with np.load(path) as loaded:
        arrays = {key: loaded[key] for key in loaded.files}
    arrays["history"][0, COLUMN["best"]] = np.nan
    np.savez(path, **arrays)  # type: ignore[arg-type]
    files = ("config.toml", "rep_00/history.csv", "rep_00/checkpoint.npz", "rep_01/history.csv")
    before = {name: (run / name).read_bytes() for name in files}
    extended = tiny_config(generations=3, replications=2)
    with pytest.raises(CheckpointError, match=r"rep_01/checkpoint\.npz' is inconsistent"):
        evolve(extended, run, resume=True, progress=False, threads=1)
    # Nothing was extended, restamped or rewritten first: not rep_00, not the budget.
    assert {name: (run / name).read_bytes() for name in files} == before
    path.write_bytes(good)  # mended, the run resumes to the larger budget
    assert evolve(extended, run, resume=True, progress=False, threads=1)["complete"]
    assert len(read_history(run / "rep_01" / "history.csv")) == 3


def test_a_config_toml_that_is_a_directory_is_named_on_resume(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = copy_run(reference, tmp_path)
    (run / "config.toml").unlink()
    (run / "config.toml").mkdir()
    argv = ["evolve", "--out", str(run), "--resume", "--no-progress"]
    assert main(argv) == 2
    one_error_line(capsys, "config.toml' is not a file")


def test_a_summary_that_is_a_directory_is_refused_before_the_work(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = copy_run(reference, tmp_path)
    (run / "summary.json").unlink()
    (run / "summary.json").mkdir()
    history = (run / "rep_00" / "history.csv").read_text()
    argv = ["evolve", "--out", str(run), "--resume", "--generations", "3", "--no-progress"]
    assert main([*argv, "--threads", "1"]) == 2
    one_error_line(capsys, "summary.json' is not a file")
    assert (run / "rep_00" / "history.csv").read_text() == history


# --- values without bounds ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "shown"), [("", '""'), ("\u0000", '"\\0"'), ("x" * 65, '"' + "x" * 40 + '"...')]
)
def test_a_test_objects_name_is_a_label(
    name: str, shown: str, capsys: pytest.CaptureFixture[str]
) -> None:
    table = {"name": name, "shape": "sphere", "size_m": [0.02]}
    with pytest.raises(ConfigError, match="must be 1 to 64 characters, no control") as caught:
        Config({"analysis": {"test_objects": [table]}})
    assert f"analysis.test_objects[0].name = {shown}:" in str(caught.value)
    table["name"] = "x" * 64
    assert Config({"analysis": {"test_objects": [table]}}).get("analysis.test_objects")[0]["name"]


@pytest.mark.parametrize(
    ("inputs", "said"),
    [
        ((1.5, 2.5, 0.0), "activation = 1.5: must be in [0, 1]"),
        ((-0.1, 2.5, 0.0), "activation = -0.1: must be in [0, 1]"),
        ((0.5, 0.0, 0.0), "length = 0: must be > 0"),
        ((0.5, -1.0, 0.0), "length = -1: must be > 0"),
    ],
)
def test_hill_muscle_force_takes_an_activation_and_a_length_eq_1_defines(
    inputs: tuple[float, float, float], said: str
) -> None:
    from prehension_rs import hill_muscle_force

    with pytest.raises(ConfigError) as caught:
        hill_muscle_force(*inputs, 300.0)
    assert said in str(caught.value)
    assert np.isfinite(hill_muscle_force(np.array([0.0, 1.0]), 1.3, 0.0, 300.0)).all()


# --- runs and studies in each other's directories --------------------------------------------


def test_a_run_inside_another_run_is_refused(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = copy_run(reference, tmp_path)
    inner = run / "sub"
    argv = ["evolve", "--preset", "quick", "--out", str(inner), "--no-progress"]
    assert main(argv) == 2
    one_error_line(capsys, f"is inside the run directory {str(run)!r}")
    assert not inner.exists()


def test_a_study_into_a_run_directory_is_refused(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from prehension_rs.study import load_study, run_study

    run = copy_run(reference, tmp_path)
    path = tmp_path / "s.toml"
    path.write_text('[study]\npreset = "quick"\nreplications = 1\n[conditions.a]\n')
    before = sorted(p.name for p in run.iterdir())
    for out in (run, run / "deeper"):
        with pytest.raises(RunDirError, match="a run directory of evolve: a study writes"):
            run_study(load_study(path), out, threads=1, progress=False)
    assert sorted(p.name for p in run.iterdir()) == before
    assert main(["study", str(path), "--out", str(run), "--no-progress"]) == 2
    one_error_line(capsys, "is a run directory of evolve")


def test_a_study_names_the_condition_whose_directory_it_cannot_use(
    reference: Path, tmp_path: Path
) -> None:
    from prehension_rs.study import load_study, run_study

    path = tmp_path / "s.toml"
    path.write_text('[study]\npreset = "quick"\nreplications = 1\n[conditions.a]\n')
    study, out = load_study(path), tmp_path / "out"
    shutil.copytree(reference, out / "a")  # another run, of another config
    with pytest.raises((ConfigError, RunDirError, CheckpointError)) as caught:
        run_study(study, out, threads=1, progress=False)
    assert str(caught.value).startswith(f"condition 'a' ({str(out / 'a')!r}): ")
    (out / "a" / "config.toml").unlink()  # results, and no config: not a run of this study
    with pytest.raises(
        RunDirError, match=r"condition 'a': .* holds results .* no config\.toml"
    ) as no_config:
        run_study(study, out, threads=1, progress=False)
    assert "pass --resume" not in str(no_config.value)
