"""The smaller things of issue 24 item 8: the same flag means the same thing on every
command, `--preset` wherever a config is built, numbers printed as numbers, and the
figures each command writes."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np
import pytest

from conftest import tiny_config
from prehension_rs import Config, evolve, load_config, model_info
from prehension_rs.cli import build_parser, main
from prehension_rs.model_text import tidy_floats


def commands() -> dict[str, argparse.ArgumentParser]:
    """Every leaf command's parser, by its name (``test objects``)."""
    found: dict[str, argparse.ArgumentParser] = {}

    def walk(parser: argparse.ArgumentParser, name: str) -> None:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs:
            found[name] = parser
        for action in subs:
            for sub, child in action.choices.items():
                walk(child, f"{name} {sub}".strip())

    walk(build_parser(), "")
    return found


def options(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    """The options a user sees (hidden aliases left out), by flag."""
    shown = [a for a in parser._actions if a.help != argparse.SUPPRESS]
    return {flag: a for a in shown for flag in a.option_strings}


def test_a_flag_has_one_meaning_on_every_command() -> None:
    seen: dict[str, dict[str, set[str]]] = {}
    for name, parser in commands().items():
        for flag, action in options(parser).items():
            seen.setdefault(flag, {}).setdefault(str(action.help).split(";")[0], set()).add(name)
    # One help text (before any command's own addition after ";") per flag.
    for flag in ("--threads", "--no-progress", "--config", "--no-gif", "--preset"):
        assert len(seen[flag]) == 1, (flag, seen[flag])
    # --replication picks replications of a run; the plural is only evolve's count.
    assert set().union(*seen["--replications"].values()) == {"evolve"}
    assert {"replay", "behaviour", "test positions", "test objects"} <= set().union(
        *seen["--replication"].values()
    )
    # Every command that builds a config takes the preset, the file and the overrides.
    for name, parser in commands().items():
        if "--config" in options(parser):
            assert {"--preset", "--set"} <= set(options(parser)), name
        if any(a.dest == "run_dir" for a in parser._actions):
            assert "--set" in options(parser), name


def test_the_old_spellings_still_work(tmp_path: Path) -> None:
    run = tmp_path / "run"
    evolve(tiny_config(generations=1), run, progress=False, threads=1)
    argv = ["test", "objects", str(run), "--out", str(tmp_path / "o"), "--no-progress"]
    assert main([*argv, "--replications", "0", "--set", "analysis.test_objects=" + CUBE]) == 0
    assert (tmp_path / "o" / "objects_rep_00.csv").is_file()
    assert main(["script", "--set", "trials.count=2", "--replay", "1", "--no-gif", "--out",
                 str(tmp_path / "s")]) == 0  # fmt: skip
    assert (tmp_path / "s" / "script_t01.glb").is_file()


CUBE = '[{ name = "cube", shape = "box", size_m = [0.04, 0.04, 0.04] }]'


@pytest.mark.parametrize("command", ["info", "script", "bench"])
def test_commands_that_build_a_config_take_a_preset(
    command: str, capsys: pytest.CaptureFixture[str]
) -> None:
    n = model_info(load_config("quick"))["n_trials"]
    assert n != model_info(load_config("paper"))["n_trials"]
    extra = {"info": ["--json"], "script": [], "bench": ["--json", "--genomes", "1"]}[command]
    assert main([command, "--preset", "quick", *extra]) == 0
    out = capsys.readouterr().out
    if command == "info":
        assert json.loads(out)["n_trials"] == n
    elif command == "script":
        assert f"over {n} trials" in out
    else:
        steps = Config(load_config("quick")).to_dict()["trials"]["steps"]
        assert json.loads(out)["control_steps"] == n * steps
    assert main([command, "--preset", "fast"]) == 2
    assert "unknown preset 'fast'; allowed: paper, quick" in capsys.readouterr().err


def test_info_json_prints_floats_rounded_to_12_digits(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", "--json"]) == 0
    text = capsys.readouterr().out
    info = json.loads(text)
    floats: list[float] = []

    def collect(value: object) -> None:
        if isinstance(value, float):
            floats.append(value)
        elif isinstance(value, dict):
            for v in value.values():
                collect(v)
        elif isinstance(value, list):
            for v in value:
                collect(v)

    collect(info)
    assert floats and all(x == float(f"{x:.12g}") for x in floats)
    assert "99999999" not in text and "00000001" not in text
    # Still numbers, and within rounding of the model's own.
    raw = model_info(load_config("paper"))
    assert info["total_mass_kg"] == pytest.approx(raw["total_mass_kg"], rel=1e-11)
    assert tidy_floats({"a": [59.99999999999999, 2, "x"]}) == {"a": [60.0, 2, "x"]}


def test_script_prints_the_trials_own_score_and_its_share(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    table = tmp_path / "t.csv"
    assert main(["script", "--set", "trials.count=2", "--csv", str(table)]) == 0
    out = capsys.readouterr().out
    assert "F of trial (0..1)" in out and "share of F" in out
    with open(table, encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        assert float(r["trial_f"]) == pytest.approx(2 * float(r["f_share"]))
        assert 0.0 <= float(r["trial_f"]) <= 1.0


def test_the_fitness_figure_has_a_held_trials_panel(tmp_path: Path) -> None:
    from prehension_rs import plots

    history = {
        "generation": np.arange(3.0),
        "best": np.array([0.1, 0.5, 0.9]),
        "mean": np.array([0.05, 0.2, 0.4]),
        "best_held_trials": np.array([0.0, 7.0, 17.0]),
    }
    (svg,) = plots.plot_fitness({0: history}, tmp_path, formats=("svg",), n_trials=18)
    text = svg.read_text()
    assert "trials held" in text and "no held-trial counts" not in text
    old = {k: v for k, v in history.items() if k != "best_held_trials"}
    (svg,) = plots.plot_fitness({0: old}, tmp_path, formats=("svg",))
    assert "no held-trial counts" in svg.read_text()
