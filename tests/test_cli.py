"""The command line through ``main([...])``: exit codes, files, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import one_error_line, tiny_config
from prehension_rs._toml import dumps
from prehension_rs.cli import build_parser, main


@pytest.fixture
def tiny_file(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(dumps(tiny_config(generations=2)))
    return path


def test_every_command_and_option_has_help() -> None:
    def check(parser: object) -> None:
        for action in parser._actions:  # type: ignore[attr-defined]
            if action.dest == "help":
                continue
            assert action.help, f"{parser.prog}: {action.dest} has no help"  # type: ignore[attr-defined]
            for sub in getattr(action, "choices", None) or {}:
                if hasattr(action.choices[sub], "_actions"):
                    check(action.choices[sub])

    check(build_parser())


@pytest.mark.parametrize("argv", [["--help"], ["evolve", "--help"], ["figure", "muscle", "--help"]])
def test_help_exits_zero(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 0
    assert "usage" in capsys.readouterr().out


def test_info_text_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info"]) == 0
    text = capsys.readouterr().out
    assert "total mass" in text and "DOFs (27)" in text
    assert main(["info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert len(info["dofs"]) == 27
    assert info["n_params"] == 381
    assert abs(info["total_mass_kg"] - 0.52047) < 0.0026
    for dof in info["dofs"]:
        assert dof["lo_deg"] <= dof["hi_deg"]
        assert dof["name"] in text


def test_info_with_overrides(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", "--json", "--set", "trials.count=2"]) == 0
    assert json.loads(capsys.readouterr().out)["n_trials"] == 2


def test_figure_muscle_writes_a_png(tmp_path: Path) -> None:
    out = tmp_path / "muscle.png"
    assert main(["figure", "muscle", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_redrawn_figure_has_the_same_bytes(tmp_path: Path) -> None:
    """A figure drawn twice is the same file (an SVG without a date, its ids from a fixed
    salt; a PNG; a PDF without a date), so redrawing a figure that did not change changes
    nothing."""
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    for name in ("muscle.svg", "muscle.png", "muscle.pdf"):
        first, second = tmp_path / "a" / name, tmp_path / "b" / name
        assert main(["figure", "muscle", "--out", str(first)]) == 0
        assert main(["figure", "muscle", "--out", str(second)]) == 0
        assert first.read_bytes() == second.read_bytes()
    assert b"<dc:date>" not in (tmp_path / "a" / "muscle.svg").read_bytes()


def test_bench_json(capsys: pytest.CaptureFixture[str], tiny_file: Path) -> None:
    argv = ["bench", "--json", "--threads", "1", "--genomes", "2", "--config", str(tiny_file)]
    assert main(argv) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["evaluations"] == 2 and result["threads"] == 1
    assert result["control_steps"] == 2 * 2 * 40
    assert result["control_steps_per_s"] > 0 and result["evaluations_per_s"] > 0


def test_evolve_writes_results(
    tmp_path: Path, tiny_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    argv = ["evolve", "--config", str(tiny_file), "--out", str(out), "--no-progress", "--seed", "3"]
    assert main(argv) == 0
    assert "done: best fitness" in capsys.readouterr().out
    for name in (
        "config.toml",
        "summary.json",
        "rep_00/history.csv",
        "rep_00/best_genomes.npy",
        "rep_00/checkpoint.npz",
        "rep_00/final_population.npy",
        "rep_00/final_fitness.npy",
    ):
        assert (out / name).is_file(), name
    assert "seed = 3" in (out / "config.toml").read_text()
    # The same command again is refused; with --resume it is a no-op.
    assert main(argv) == 2
    assert "already holds results" in one_error_line(capsys)
    assert main([*argv, "--resume"]) == 0


def test_evolve_with_the_quick_preset_resolves(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Resolve only: an unknown key stops the run before anything is evaluated or written.
    out = tmp_path / "q"
    assert main(["evolve", "--preset", "quick", "--out", str(out), "--set", "trials.nope=1"]) == 2
    assert "nope" in one_error_line(capsys)
    assert not out.exists()


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        ([], "command is required"),
        (["frobnicate"], "invalid choice"),
        (["figure"], "figure needs a name"),
        (["figure", "muscle"], "--out"),
        (["evolve"], "--out"),
        (
            ["evolve", "--preset", "fast", "--out", "{tmp}/x"],
            "unknown preset 'fast'; allowed: paper, quick",
        ),
        (["evolve", "--generations", "0", "--out", "{tmp}/x"], "--generations: must be >= 1"),
        (["evolve", "--replications", "-1", "--out", "{tmp}/x"], "--replications"),
        (["evolve", "--seed", "abc", "--out", "{tmp}/x"], "expected an integer"),
        (["evolve", "--set", "evolution.population=0", "--out", "{tmp}/x"], "population"),
        (["evolve", "--set", "nonsense", "--out", "{tmp}/x"], r"section.key=value"),
        (
            ["evolve", "--set", "evolution.trial_order=weakest", "--out", "{tmp}/x"],
            "evolution.trial_order: unknown variant `weakest`, expected `trial` or "
            "`parent_weakest_first`",
        ),
        (["evolve", "--set", "bogus.key=1", "--out", "{tmp}/x"], "bogus"),
        (
            ["evolve", "--config", "{tmp}/missing.toml", "--out", "{tmp}/x"],
            "cannot read config file",
        ),
        (["evolve", "--resume", "--out", "{tmp}/x"], "nothing to resume"),
        (["evolve", "--threads", "0", "--out", "{tmp}/x"], "--threads"),
        (["bench", "--genomes", "0"], "--genomes"),
        # Retired keys: only the value that is today's behaviour still loads.
        (["info", "--set", "physics.substeps=2"], "physics.substeps = 2: retired; only 1 "),
        (
            ["info", "--set", 'physics.articulation="split"'],
            'physics.articulation = "split": retired; only "one" remains',
        ),
        (
            ["info", "--set", "physics.finger_root_armature=0.0"],
            "physics.finger_root_armature = 0.0: retired; only 0.0001 remains",
        ),
        (
            ["info", "--set", "physics.additional_solver_iterations=99"],
            "physics.additional_solver_iterations = 99: retired",
        ),
        (["info", "--set", "physics.ccd=true"], "physics.ccd = true: retired; only false "),
        (["info", "--bogus"], "unrecognized arguments"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    argv: list[str], needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    assert needle in one_error_line(capsys)
    assert not (tmp_path / "x").exists()


def test_unwritable_figure_path_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["figure", "muscle", "--out", str(tmp_path / "no" / "such" / "dir.png")]) == 2
    one_error_line(capsys)


def test_config_prints_the_resolved_toml(capsys: pytest.CaptureFixture[str]) -> None:
    from prehension_rs._toml import loads

    assert main(["config", "--preset", "quick", "--set", "evolution.seed=4"]) == 0
    resolved = loads(capsys.readouterr().out)
    assert resolved["evolution"]["population"] == 20
    assert resolved["evolution"]["seed"] == 4


def test_the_missing_command_error_names_every_command_of_the_table(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from prehension_rs.cli._registry import COMMANDS

    assert main([]) == 2
    line = one_error_line(capsys)
    listed = line.split("(", 1)[1].split(")", 1)[0].split(", ")
    assert sorted(listed) == sorted(c.name for c in COMMANDS)
    assert len(listed) == len(COMMANDS)
