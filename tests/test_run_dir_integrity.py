"""What the fourth hostile-input probe left open: a run directory's files are read only
as ``evolve`` writes them (a history's generations in order, its counts within what an
evaluation measures, a best genome paired with its own generation's row, an origin record
named when it is the damaged file), and the API's arguments of the wrong kind are the
package's own errors, with the command line's options named by the command line."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from conftest import copy_run, edit_history_line, one_error_line, set_field, tiny_config
from prehension_rs import Config, ConfigError, Evaluator, GAError, RunDirError, evolve
from prehension_rs._native import max_genomes, merge_layers, thread_limit
from prehension_rs.campaign import replication_table
from prehension_rs.cli import main
from prehension_rs.ga import GAState, TruncationGA
from prehension_rs.run_dir import load_genome, open_run
from prehension_rs.study import load_study

# --- a history as evolve writes it ------------------------------------------------------------


@pytest.mark.parametrize("generation", ["0", "2", "5"])
def test_a_generation_duplicated_or_out_of_order_is_refused(
    generation: str, reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = copy_run(reference, tmp_path)
    edit_history_line(run, 3, set_field("generation", generation))  # the second row: generation 1
    with pytest.raises(RunDirError, match=rf"line 3: generation {generation}, where evolve "):
        open_run(run).history(0)
    assert main(["plot", str(run)]) == 2
    one_error_line(capsys, "duplicated, missing or out of order")


@pytest.mark.parametrize(
    ("column", "value", "allowed"),
    [
        ("best_held_trials", "3", "[0, 2]"),  # 2 trials
        ("best_grasped_trials", "-1", "[0, 2]"),
        ("best_longest_grasp_run", "21", "[0, 20]"),  # 40 steps, scored from step 20
        ("best", "1.5", "[0, 1]"),
        ("worst", "-0.25", "[0, 1]"),
        ("best_grasp_fraction", "2.0", "[0, 1]"),
    ],
)
def test_a_count_or_fraction_no_evaluation_gives_is_refused(
    column: str,
    value: str,
    allowed: str,
    reference: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    run = copy_run(reference, tmp_path)
    edit_history_line(run, 2, set_field(column, value))
    expected = f"line 2: {column} is {float(value)!r}" if "." in value else f"{column} is {value}"
    with pytest.raises(RunDirError, match=rf"{expected}, where ") as caught:
        open_run(run).history(0)
    counted = "trials" in column or "run" in column  # bounded by the run's sizes
    sizes = "a run of 2 trials of 20 scored steps" if counted else "where evolve writes"
    assert allowed in str(caught.value) and sizes in str(caught.value)
    assert main(["table", str(run), "--threads", "1"]) == 2
    one_error_line(capsys, column, allowed)


def test_more_trials_held_than_grasped_is_refused(reference: Path, tmp_path: Path) -> None:
    run = copy_run(reference, tmp_path)
    edit_history_line(run, 2, set_field("best_grasped_trials", "0"))
    edit_history_line(run, 2, set_field("best_held_trials", "1"))
    with pytest.raises(
        RunDirError, match=r"held_trials is 1, .* at most best_grasped_trials \(0\)"
    ):
        open_run(run).history(0)


def test_a_history_is_checked_against_the_run_s_own_trials_not_the_overrides(
    reference: Path, tmp_path: Path
) -> None:
    """``--set trials.count=1`` changes what is evaluated now, not what a history of the
    run's 2 trials of 20 scored steps may hold."""
    run = copy_run(reference, tmp_path)
    edit_history_line(run, 2, set_field("best_grasped_trials", "2"))
    edit_history_line(run, 2, set_field("best_held_trials", "2"))
    edit_history_line(run, 2, set_field("best_longest_grasp_run", "20"))
    for overrides in (["trials.count=1"], ["trials.score_from_step=35"]):
        opened = open_run(run, overrides)
        assert opened.limits == (2, 20, 10)
        assert opened.history(0)["best_held_trials"][0] == 2
    assert open_run(run, ["trials.count=1"]).n_trials == 1


def test_a_count_not_measured_still_reads(reference: Path, tmp_path: Path) -> None:
    """An older layout's counts read as NaN: not measured, not out of range."""
    run = copy_run(reference, tmp_path)
    edit_history_line(run, 2, set_field("best_held_trials", "nan"))
    assert np.isnan(open_run(run).history(0)["best_held_trials"][0])


# --- a best genome and its generation's row ---------------------------------------------------


def test_the_champion_is_the_best_genome_of_its_own_history_row(reference: Path) -> None:
    run = open_run(reference)
    history, genome = run.champion(0)
    rows = np.load(reference / "rep_00" / "best_genomes.npy")
    assert len(history["best"]) == rows.shape[0] == 2
    np.testing.assert_array_equal(genome, rows[-1])
    again = Evaluator(run.config, 1).evaluate(genome[None, :])[0]
    assert again == history["best"][-1]  # the logged F of that generation, bit for bit


@pytest.mark.parametrize("longer", ["history", "best_genomes"])
def test_files_one_generation_apart_are_paired_on_the_generations_they_share(
    longer: str, reference: Path, tmp_path: Path
) -> None:
    """A run being written, or killed between its history and its best genomes, holds one
    more row in one of them: the table pairs the first generation's row and genome, never
    the logged F of one generation with the genes of another."""
    run = copy_run(reference, tmp_path)
    rep = run / "rep_00"
    if longer == "history":  # best_genomes.npy cut back to generation 0
        np.save(rep / "best_genomes.npy", np.load(rep / "best_genomes.npy")[:1])
    else:  # history.csv cut back to generation 0
        lines = (rep / "history.csv").read_text().splitlines()
        (rep / "history.csv").write_text("\n".join(lines[:2]) + "\n")
    opened = open_run(run)
    history, genome = opened.champion(0)
    first = np.load(reference / "rep_00" / "best_genomes.npy")[0]
    np.testing.assert_array_equal(genome, first)
    assert history["generation"].tolist() == [0.0]
    (row,) = replication_table(opened, threads=1)
    assert row["generations"] == 1
    assert row["best_f"] == row["f_again"]  # the same generation's genome and F


def test_a_first_generation_caught_between_its_two_files_is_read_again(
    reference: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``table`` on a live run, just as a replication logs its first generation: its
    history row is there, its best genome not yet. The reader waits and reads again, and
    pairs the genome once it is written; with none written it says there is none yet."""
    from prehension_rs.run_dir import reading

    run = copy_run(reference, tmp_path)
    rep = run / "rep_00"
    lines = (rep / "history.csv").read_text().splitlines()
    (rep / "history.csv").write_text("\n".join(lines[:2]) + "\n")
    first = np.load(rep / "best_genomes.npy")[:1]
    (rep / "best_genomes.npy").unlink()
    waits: list[float] = []

    def writer_catches_up(seconds: float) -> None:
        waits.append(seconds)
        np.save(rep / "best_genomes.npy", first)

    monkeypatch.setattr(reading.time, "sleep", writer_catches_up)
    opened = open_run(run)
    (row,) = replication_table(opened, threads=1)
    assert waits == [reading._REREAD_S]
    assert (row["generations"], row["best_f"]) == (1, row["f_again"])
    np.testing.assert_array_equal(opened.champion(0)[1], first[0])

    (rep / "best_genomes.npy").unlink()
    monkeypatch.setattr(reading.time, "sleep", waits.append)
    with pytest.raises(RunDirError, match=r"best_genomes\.npy' does not exist: no best genome"):
        opened.champion(0)
    assert waits[1:] == [reading._REREAD_S] * (reading._READS - 1)


def test_files_written_together_are_read_once_without_waiting(
    reference: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The common case reads each file once; best genomes lost beside a history of several
    generations are refused at once, as lost: no writer will bring them."""
    from prehension_rs.run_dir import reading

    def no_wait(seconds: float) -> None:
        raise AssertionError(f"waited {seconds} s")

    monkeypatch.setattr(reading.time, "sleep", no_wait)
    opened = open_run(reference)
    assert opened.champion(0)[0]["generation"].tolist() == [0.0, 1.0]
    assert [row["generations"] for row in replication_table(opened, threads=1)] == [2]
    run = copy_run(reference, tmp_path)
    (run / "rep_00" / "best_genomes.npy").unlink()
    with pytest.raises(RunDirError, match=r"does not exist but history\.csv has 2 generations"):
        open_run(run).champion(0)


def test_the_best_finished_are_ranked_and_tested_by_their_own_generations_genes(
    reference: Path, tmp_path: Path
) -> None:
    """A best genome saved ahead of its history row (a write under way) is not the one that
    ``test --best``, ``report`` or ``best_replication`` take for the last row's."""
    from prehension_rs.campaign import best_finished
    from prehension_rs.run_dir import best_replication

    run = copy_run(reference, tmp_path)
    path = run / "rep_00" / "best_genomes.npy"
    rows = np.load(path)
    ahead = np.zeros_like(rows[:1])
    np.save(path, np.concatenate([rows, ahead]))
    opened = open_run(run)
    np.testing.assert_array_equal(opened.best_genome(0), ahead[0])  # the file's last row
    (best,) = best_finished(opened, 1, threads=1)
    np.testing.assert_array_equal(best["genome"], rows[-1])
    assert best["f_again"] == opened.champion(0)[0]["best"][-1]
    assert best_replication(opened) == 0  # read, not refused


def test_files_further_apart_are_refused(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = copy_run(reference, tmp_path)
    path = run / "rep_00" / "best_genomes.npy"
    rows = np.load(path)
    np.save(path, np.concatenate([rows, rows]))  # 4 rows beside a history of 2
    with pytest.raises(RunDirError, match=r"holds 4 generations' best genomes but history"):
        open_run(run).champion(0)
    assert main(["table", str(run), "--threads", "1"]) == 2
    one_error_line(capsys, "not written together by evolve")


@pytest.mark.parametrize("kind", ["fifo", "directory"])
def test_a_best_genomes_file_that_is_not_a_file_is_named_as_such(
    kind: str, reference: Path, tmp_path: Path
) -> None:
    run = copy_run(reference, tmp_path)
    path = run / "rep_00" / "best_genomes.npy"
    path.unlink()
    if kind == "fifo":
        os.mkfifo(path)
    else:
        path.mkdir()
    opened = open_run(run)
    for read in (opened.best_genome, opened.champion):
        with pytest.raises(RunDirError, match=rf"is a {kind.upper() if kind == 'fifo' else kind}"):
            read(0)


def test_replications_are_integers_of_the_run(reference: Path) -> None:
    run = open_run(reference)
    for bad in ("x", True, 1.0, 5):
        for read in (run.history, run.best_genome, run.champion, run.trial_order):
            with pytest.raises(RunDirError, match=r"has no replication .* \(has: 0\)"):
                read(bad)  # type: ignore[arg-type]
    assert run.best_genome(np.int64(0)).shape == (run.n_params,)


# --- an origin record named when it is the damaged file -----------------------------------


@pytest.fixture(scope="module")
def seeded(tmp_path_factory: pytest.TempPathFactory, reference: Path) -> Path:
    out = tmp_path_factory.mktemp("seeded") / "run"
    evolve(tiny_config(generations=1, seed=11), out, progress=False, threads=1, from_run=reference)
    return out


@pytest.mark.parametrize(
    ("text", "said"),
    [
        ("{not json", "cannot read"),
        ('{"format": 1}', "is not an origin record of this program"),
        ("[" * 30_000, "cannot read"),  # a RecursionError in json
    ],
)
def test_a_damaged_origin_record_is_named_not_the_config(
    text: str, said: str, seeded: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = copy_run(seeded, tmp_path)
    (run / "origin.json").write_text(text)
    with pytest.raises(RunDirError, match=rf"origin\.json' {said}|{said} .*origin\.json") as caught:
        open_run(run)
    assert "config.toml" not in str(caught.value)
    assert main(["plot", str(run)]) == 2
    one_error_line(capsys, "origin.json")


def test_an_origin_record_of_another_population_names_both_files(
    seeded: Path, tmp_path: Path
) -> None:
    run = copy_run(seeded, tmp_path)
    record = json.loads((run / "origin.json").read_text())
    record["population_sha256"] = "0" * 64
    (run / "origin.json").write_text(json.dumps(record))
    with pytest.raises(RunDirError, match=r"config\.toml and origin\.json of .* are not the"):
        open_run(run)
    assert open_run(seeded).replications == (0,)  # the record as written opens


# --- the API: the package's own exceptions ----------------------------------------------------


@pytest.mark.parametrize(
    ("call", "error", "said"),
    [
        (lambda: open_run(None), RunDirError, "run directory must be a path"),
        (lambda: open_run(""), RunDirError, "run directory must name a file or directory"),
        (lambda: load_genome(None), RunDirError, "genome file must be a path"),
        (lambda: load_genome(b"x.npy"), RunDirError, "genome file must be a path"),
        (lambda: load_study(None), ConfigError, "study file must be a path"),
        (lambda: Config.from_layers("abc"), ConfigError, "got a str"),
        (lambda: Config.from_layers(3), ConfigError, "got an int"),
        (lambda: Config.from_layers([3]), ConfigError, "layer 0 is an int"),
        (lambda: Config.from_layers([("a", "")], "x"), ConfigError, "wrap it in a list"),
        (lambda: merge_layers(None), ConfigError, "layers must be a list of (origin, data)"),
        (lambda: merge_layers([("a", "")], [3]), ConfigError, "got 3 (an int)"),
        (lambda: max_genomes(-1), ConfigError, "n_params must be an integer >= 0, got -1"),
        (lambda: max_genomes(True), ConfigError, "got True (a bool)"),
        (lambda: max_genomes(2.0), ConfigError, "got 2.0 (a float)"),
    ],
)
def test_api_arguments_of_the_wrong_kind_are_the_packages_errors(
    call: object, error: type[Exception], said: str
) -> None:
    with pytest.raises(error) as caught:
        call()  # type: ignore[operator]
    assert said in str(caught.value)


def test_layers_and_overrides_given_right_still_merge() -> None:
    layers = [("a", "[trials]\ncount = 2\n"), ("b", {"trials": {"steps": 500}})]
    config = Config.from_layers(layers, None)
    assert (config.get("trials.count"), config.get("trials.steps")) == (2, 500)
    assert Config.from_layers(iter(layers), ("trials.count=4",)).get("trials.count") == 4
    assert merge_layers(layers) == {"trials": {"count": 2, "steps": 500}}
    assert max_genomes(np.int64(381)) == max_genomes(381) == (2 << 30) // (8 * 381)


def _ga() -> TruncationGA:
    rng = np.random.default_rng(0)
    return TruncationGA(
        381, population=4, parents=2, copies_per_parent=2, mutation_rate=0.1, rng=rng
    )


@pytest.mark.parametrize("generation", [-1, 1.5, True, "3", None])
def test_a_ga_state_with_a_generation_that_is_no_count_is_refused(generation: object) -> None:
    ga = _ga()
    state = ga.get_state()
    bad = GAState(
        population=state.population,
        fitness=state.fitness,
        generation=generation,  # type: ignore[arg-type]
        rng_state_json=state.rng_state_json,
    )
    with pytest.raises(GAError, match="generation must be an integer >= 0"):
        ga.set_state(bad)
    assert ga.generation == 0
    good = GAState(state.population, state.fitness, np.int64(7), state.rng_state_json)
    ga.set_state(good)
    assert ga.generation == 7 and type(ga.generation) is int


def test_a_deeply_nested_rng_state_is_a_ga_error_not_a_recursion_error() -> None:
    ga = _ga()
    state = ga.get_state()
    deep = GAState(state.population, state.fitness, 0, "[" * 100_000 + "]" * 100_000)
    with pytest.raises(GAError, match="not the JSON of a generator state"):
        ga.set_state(deep)


# --- the command line names its own options -------------------------------------------------


def test_threads_beyond_the_limit_are_refused_by_the_option(
    capsys: pytest.CaptureFixture[str],
) -> None:
    most, rule = thread_limit()
    assert rule.startswith(f"an integer in [1, {most}] (at most 4 per CPU")
    assert main(["table", "no_such_run", "--threads", str(most + 1)]) == 2
    err = capsys.readouterr().err
    assert f"argument --threads: must be {rule}, got {most + 1}" in err
    assert "None" not in err and "Traceback" not in err
    with pytest.raises(ConfigError, match=rf"threads = {most + 1}: must be .* or None"):
        Evaluator(Config(), most + 1)  # the API names its own argument


def test_evolve_checks_threads_against_this_machine_only_for_the_local_backend(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """With ``--backend ray``, ``--threads`` is each actor's, on the cluster's nodes: the
    option takes it; with the local backend it is refused before anything is written."""
    from prehension_rs.cli._registry import build_parser

    most, rule = thread_limit()
    out = tmp_path / "run"
    argv = ["evolve", "--out", str(out), "--threads", str(most + 1)]
    args = build_parser().parse_args([*argv, "--backend", "ray"])
    assert args.threads == most + 1
    assert main(argv) == 2
    one_error_line(capsys, f"--threads {most + 1}: must be {rule}")
    assert not out.exists()


@pytest.mark.parametrize(("option", "value"), [("--actors", "2"), ("--address", "auto")])
def test_ray_options_without_the_ray_backend_name_the_options(
    option: str, value: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert main(["evolve", "--preset", "quick", "--out", str(out), option, value]) == 2
    one_error_line(capsys, f"{option} is only used with --backend ray")
    assert not out.exists()
