"""The third hostile-input probe (2026-12-25): each input it found answered with a raw
error, a misleading one, or silently, and its siblings. One line and exit 2 from the CLI;
one of the package's exceptions from Python; no work done before an output that cannot be
written is refused."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import copy_run, one_error_line, tiny_config
from prehension_rs import ConfigError, GAError, RunDirError, TruncationGA, load_config
from prehension_rs._files import atomic_write_text
from prehension_rs._toml import dumps
from prehension_rs.cli import main
from prehension_rs.run_dir import open_run
from prehension_rs.study import load_study


def _tripwire(monkeypatch: pytest.MonkeyPatch, *targets: tuple[Any, str]) -> None:
    """Replaces each ``(module, name)`` with a function that fails the test if called: the
    proof that a command refused its input before the work."""

    def tripped(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("the work ran before the input was checked")

    for module, name in targets:
        monkeypatch.setattr(module, name, tripped)


# --- outputs whose directory is missing: named, and refused before the work ---------------


def test_a_write_into_a_missing_directory_names_the_file_not_its_temporary(
    tmp_path: Path,
) -> None:
    target = tmp_path / "nodir" / "x.txt"
    with pytest.raises(FileNotFoundError) as caught:
        atomic_write_text(target, "x")
    assert caught.value.filename == str(target)
    assert "its directory" in str(caught.value) and ".tmp" not in str(caught.value)
    with pytest.raises(IsADirectoryError) as caught_dir:
        atomic_write_text(tmp_path, "x")
    assert caught_dir.value.filename == str(tmp_path)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["figure", "muscle", "--out", "nodir/m.png"], "--out 'nodir/m.png'"),
        (["script", "--csv", "nodir/x.csv"], "--csv 'nodir/x.csv'"),
    ],
)
def test_an_output_file_in_a_missing_directory_is_refused_by_its_option(
    argv: list[str],
    needle: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import prehension_rs._native as native
    import prehension_rs.viz.muscle as muscle

    _tripwire(monkeypatch, (native, "run_ceiling"), (muscle, "plot_muscle"))
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    one_error_line(capsys, needle, "its directory 'nodir' does not exist")


def test_report_checks_its_out_before_it_evaluates(
    reference: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import prehension_rs.report as report

    _tripwire(monkeypatch, (report, "run_report"))
    (tmp_path / "afile").write_text("")
    assert main(["report", str(reference), "--out", str(tmp_path / "afile" / "r.html")]) == 2
    one_error_line(capsys, "--out", "is not a directory")
    assert main(["report", str(reference), "--out", str(tmp_path)]) == 2
    one_error_line(capsys, "--out", "is a directory; give a file name")


# --- presets -----------------------------------------------------------------------------


def test_an_empty_preset_is_refused_not_read_as_the_papers(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["config", "--preset", ""]) == 2
    one_error_line(capsys, "unknown preset ''; allowed: paper, quick")


def test_a_preset_given_on_resume_must_describe_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = tmp_path / "tiny.toml"
    config.write_text(dumps(tiny_config(generations=1)))
    out = str(tmp_path / "run")
    start = ["evolve", "--config", str(config), "--out", out, "--no-progress"]
    assert main([*start, "--set", "evolution.mutation_rate=0.02"]) == 0
    capsys.readouterr()
    # The paper's preset with the same file but without the --set is another run.
    assert main([*start, "--preset", "paper", "--resume", "--generations", "2"]) == 2
    one_error_line(capsys, "--preset paper does not describe the run", "mutation_rate")
    assert len(open_run(out).history(0)["best"]) == 1
    # With every option the run was started with, it resumes.
    again = [*start, "--set", "evolution.mutation_rate=0.02", "--preset", "paper"]
    assert main([*again, "--resume", "--generations", "2"]) == 0
    assert len(open_run(out).history(0)["best"]) == 2


def _evolve_without(
    tmp_path: Path, preset: str, keys: tuple[str, ...], **evolution: int
) -> list[str]:
    """``evolve --preset PRESET`` of a tiny config file that states none of the
    ``[evolution]`` ``keys``, into ``tmp_path/run``."""
    doc = tiny_config(**evolution)
    for key in keys:
        del doc["evolution"][key]
    config = tmp_path / "tiny.toml"
    config.write_text(dumps(doc))
    return ["evolve", "--preset", preset, "--config", str(config), "--out", str(tmp_path / "run")]


def test_a_preset_on_resume_takes_the_runs_own_budget_and_seed_where_none_is_given(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # The file states neither the replications nor the seed: --preset paper alone asks for
    # the paper's 10 and seed 1, which the run, started with 11 and seed 5, is not.
    out = str(tmp_path / "run")
    start = _evolve_without(tmp_path, "paper", ("replications", "seed"), generations=1)
    assert main([*start, "--no-progress", "--replications", "11", "--seed", "5"]) == 0
    capsys.readouterr()
    # Not refused for the budget or seed it was started with, which are not given again.
    assert main([*start, "--no-progress", "--resume"]) == 0
    assert open_run(out).replications == tuple(range(11))
    capsys.readouterr()
    assert main([*start, "--no-progress", "--resume", "--seed", "6"]) == 2
    one_error_line(capsys, "--preset paper does not describe the run", "seed")


def test_a_budget_the_preset_states_on_resume_is_held_to_the_resumes_rules(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # The quick preset states 15 generations: a run started with 16 is not described by it.
    start = _evolve_without(tmp_path, "quick", ("generations", "replications"))
    assert main([*start, "--no-progress", "--generations", "16"]) == 0
    capsys.readouterr()
    assert main([*start, "--no-progress", "--resume"]) == 2
    one_error_line(capsys, "--preset quick does not describe the run", "generations")
    assert main([*start, "--no-progress", "--resume", "--generations", "16"]) == 0


# --- study files --------------------------------------------------------------------------


def _study(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text('[study]\npreset = "quick"\nreplications = 1\n' + text)
    return path


@pytest.mark.parametrize("name", ["study.csv", "study.md", "Study.png"])
def test_a_condition_cannot_take_the_name_of_a_study_file(tmp_path: Path, name: str) -> None:
    with pytest.raises(ConfigError, match=f"condition name '{name}' would be a file"):
        load_study(_study(tmp_path, f'[conditions."{name}"]\n'))


@pytest.mark.parametrize(
    ("text", "where", "key"),
    [
        ("[conditions.a]\nevolution = { replications = 2 }\n", "conditions.a", "replications"),
        ("[conditions.b]\nevolution.seed = 7\n", "conditions.b", "seed"),
    ],
)
def test_a_condition_cannot_change_the_seeds_or_their_number(
    tmp_path: Path, text: str, where: str, key: str
) -> None:
    with pytest.raises(ConfigError, match=rf"{where} sets evolution\.{key}"):
        load_study(_study(tmp_path, text))


def test_the_base_cannot_set_replications_which_study_replications_overrides(
    tmp_path: Path,
) -> None:
    path = tmp_path / "s.toml"
    path.write_text(
        '[study]\npreset = "quick"\nreplications = 1\n'
        "base = { evolution = { replications = 2 } }\n[conditions.a]\n"
    )
    with pytest.raises(ConfigError, match=r"study\.base sets evolution\.replications"):
        load_study(path)
    # The seed in the base is the same for every condition: allowed.
    path.write_text(
        '[study]\npreset = "quick"\nreplications = 1\n'
        "base = { evolution = { seed = 3 } }\n[conditions.a]\n"
    )
    assert load_study(path).conditions[0].config["evolution"]["seed"] == 3


# --- damaged run directories: refused, never shown as smaller runs --------------------------


def test_a_history_with_a_non_finite_fitness_is_refused(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = copy_run(reference, tmp_path)
    path = run / "rep_00" / "history.csv"
    lines = path.read_text().splitlines()
    fields = lines[-1].split(",")
    fields[1] = "nan"  # best
    lines[-1] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(RunDirError, match=r"line 3: best is 'nan', not a finite number"):
        open_run(run).history(0)
    assert main(["table", str(run), "--threads", "1"]) == 2
    one_error_line(capsys, "best is 'nan'")


def test_a_replication_whose_history_was_removed_is_an_error_not_left_out(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = copy_run(reference, tmp_path)
    (run / "rep_00" / "history.csv").unlink()
    with pytest.raises(RunDirError, match=r"is missing beside best_genomes\.npy"):
        open_run(run).histories()
    from prehension_rs.run_dir import best_replication

    # Also where a command picks the best replication itself (not "no history yet").
    with pytest.raises(RunDirError, match=r"is missing beside best_genomes\.npy"):
        best_replication(open_run(run))
    for argv in (["table", str(run), "--threads", "1"], ["plot", str(run)]):
        assert main(argv) == 2
        one_error_line(capsys, "replication 0's history was removed or lost")


def test_a_history_that_is_a_directory_is_named_as_such(reference: Path, tmp_path: Path) -> None:
    run = copy_run(reference, tmp_path)
    (run / "rep_00" / "history.csv").unlink()
    (run / "rep_00" / "history.csv").mkdir()
    with pytest.raises(RunDirError, match=r"is not a file: not a history\.csv"):
        open_run(run).history(0)


def test_a_file_named_like_a_replication_is_refused(reference: Path, tmp_path: Path) -> None:
    run = copy_run(reference, tmp_path)
    (run / "rep_01").write_text("")
    with pytest.raises(RunDirError, match=r"rep_01' is not a directory"):
        open_run(run)


def test_a_run_directory_that_is_a_file_says_so(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "afile").write_text("")
    assert main(["plot", str(tmp_path / "afile")]) == 2
    one_error_line(capsys, "is not a directory")


def test_a_float_genome_file_is_refused_with_its_own_shape(reference: Path, tmp_path: Path) -> None:
    run = copy_run(reference, tmp_path)
    np.save(run / "rep_00" / "best_genomes.npy", np.zeros((2, 381)))
    with pytest.raises(RunDirError, match=r"float64 array of shape \(2, 381\)"):
        open_run(run).best_genome(0)


# --- the Python API: the package's own exceptions -------------------------------------------


def _ga(
    n_params: int = 381, population: Any = 4, parents: Any = 2, copies: Any = 2
) -> TruncationGA:
    return TruncationGA(
        n_params,
        population=population,
        parents=parents,
        copies_per_parent=copies,
        mutation_rate=0.1,
        rng=np.random.default_rng(0),
    )


@pytest.mark.parametrize("n_params", [10**9, 10**12, 2**70])
def test_a_ga_too_large_to_allocate_is_a_ga_error(n_params: int) -> None:
    with pytest.raises(GAError, match="2 GiB"):
        _ga(n_params)


def test_ga_calls_with_wrong_kinds_are_ga_errors() -> None:
    ga = _ga()
    ga.ask()
    with pytest.raises(GAError, match="fitness must be numbers"):
        ga.tell("abcd")
    with pytest.raises(GAError, match="state must be a GAState"):
        ga.set_state({})  # type: ignore[arg-type]
    state = ga.get_state()
    state.rng_state_json = "{"
    with pytest.raises(GAError, match="not the JSON of a generator state"):
        ga.set_state(state)


def test_load_config_overrides_must_be_a_list_of_strings() -> None:
    with pytest.raises(ConfigError, match=r"got the string 'evolution\.seed=3'; wrap it"):
        load_config("quick", None, "evolution.seed=3")
    with pytest.raises(ConfigError, match=r"got 3 \(an int\)"):
        load_config("quick", None, [3])  # type: ignore[list-item]
    with pytest.raises(ConfigError, match="got an int"):
        load_config("quick", None, 5)  # type: ignore[arg-type]
    assert load_config("quick", None, None).digest() == load_config("quick").digest()


def test_open_run_overrides_must_be_a_list_of_strings(reference: Path) -> None:
    with pytest.raises(ConfigError, match=r"got the string 'evolution\.seed=3'; wrap it"):
        open_run(reference, "evolution.seed=3")
    with pytest.raises(ConfigError, match=r"got 3 \(an int\)"):
        open_run(reference, [3])  # type: ignore[list-item]
    assert open_run(reference, None).config == open_run(reference).config


# --- the fourth probe ---------------------------------------------------------------------


def test_a_genome_too_long_for_8_bytes_a_gene_is_a_ga_error_not_a_panic() -> None:
    from prehension_rs._native import max_genomes

    for n_params in (2**61, 2**61 + 1, 2**63):
        assert max_genomes(n_params) == 0
        with pytest.raises(GAError, match="too large"):
            _ga(n_params)


def test_ga_sizes_given_as_small_numpy_integers_do_not_wrap() -> None:
    with pytest.raises(GAError, match=r"population \(16\) must equal parents \(16\) x"):
        _ga(381, np.int8(16), np.int8(16), np.int8(17))
    ga = _ga(381, np.uint8(16), np.uint8(4), np.uint8(4))
    assert ga.ask().shape == (16, 381) and type(ga.population_size) is int


def test_hill_muscle_force_refuses_more_dimensions_than_it_can_view() -> None:
    from prehension_rs import hill_muscle_force

    with pytest.raises(ConfigError, match=r"^activation: an array of 33 dimensions; at most 32"):
        hill_muscle_force(np.zeros((1,) * 33), 2.5, 0.0, 300.0)
    with pytest.raises(ConfigError, match=r"^t_max: an array of 40 dimensions"):
        hill_muscle_force(1.0, 2.5, 0.0, np.full((1,) * 40, 300.0))
    assert hill_muscle_force(np.zeros((1,) * 32), 2.5, 0.0, 300.0).ndim == 32


def test_the_reports_saved_command_never_blocks_on_or_breaks_at_a_damaged_summary(
    reference: Path, tmp_path: Path
) -> None:
    import os

    from prehension_rs.report import _saved_command

    run = copy_run(reference, tmp_path)
    summary = run / "summary.json"
    summary.write_text('{"command": ["prehension-rs", "evolve", "--out", "run"]}')
    assert _saved_command(run) == "prehension-rs evolve --out run"
    summary.write_text("[" * 100_000)
    assert _saved_command(run) is None
    summary.unlink()
    os.mkfifo(summary)  # a read would block forever
    assert _saved_command(run) is None


def test_a_study_refuses_a_symlink_planted_at_a_conditions_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import prehension_rs.study as study

    _tripwire(monkeypatch, (study, "evolve"))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "keep.txt").write_text("not the study's")
    out = tmp_path / "out"
    out.mkdir()
    (out / "b").symlink_to(elsewhere)
    path = _study(tmp_path, "[conditions.a]\n[conditions.b]\n")
    assert main(["study", str(path), "--out", str(out)]) == 2
    one_error_line(capsys, f"{str(out / 'b')!r} is a symlink", "remove it")
    assert sorted(p.name for p in elsewhere.iterdir()) == ["keep.txt"]
    assert not (out / "a").exists()


def test_a_condition_name_with_a_trailing_newline_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"condition name 'a\\n' must be"):
        load_study(_study(tmp_path, '[conditions."a\\n"]\n'))


def test_figure_muscle_offers_pgf_only_where_its_tex_program_is_installed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import shutil as shell

    from prehension_rs.viz.muscle import image_formats

    monkeypatch.setattr(shell, "which", lambda name: None)
    assert "pgf" not in image_formats() and "png" in image_formats()
    out = tmp_path / "m.pgf"
    assert main(["figure", "muscle", "--out", str(out)]) == 2
    line = one_error_line(capsys, "--out", "cannot write '.pgf' images")
    assert ".png" in line and not out.exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["behaviour"],
        ["test", "positions"],
        ["test", "objects"],
    ],
)
def test_an_out_that_is_a_file_is_refused_by_name_before_the_trials_run(
    argv: list[str],
    reference: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import prehension_rs.analysis as analysis
    import prehension_rs.behaviour as behaviour

    _tripwire(
        monkeypatch,
        (behaviour, "record_behaviour"),
        (analysis, "position_test"),
        (analysis, "object_test"),
    )
    afile = tmp_path / "afile"
    afile.write_text("mine")
    assert main([*argv, str(reference), "--out", str(afile)]) == 2
    one_error_line(capsys, f"--out {str(afile)!r}")
    assert afile.read_text() == "mine"
    # A command refused before its work leaves no --out behind.
    deep = tmp_path / "x" / "deep"
    assert main([*argv, str(tmp_path / "norun"), "--out", str(deep)]) == 2
    one_error_line(capsys, "does not exist")
    assert not (tmp_path / "x").exists()
