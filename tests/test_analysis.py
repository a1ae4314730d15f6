"""Analysis commands on a tiny run (plot, replay, test positions), their bad input, and the
ablation switches (each changes what it should)."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import tiny_config
from prehension_rs import Evaluator, evolve, model_info, resolve_config
from prehension_rs._toml import dumps
from prehension_rs.analysis import POSITION_COLUMNS, open_run, position_grid
from prehension_rs.cli import main

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("analysis") / "run"
    evolve(tiny_config(generations=3, replications=2), out, progress=False, threads=2)
    return out


def one_error_line(capsys: pytest.CaptureFixture[str], *needles: str) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("prehension-rs: error: "), err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


# --- plot -----------------------------------------------------------------------------------


def test_plot_writes_png_and_svg(run_dir: Path, tmp_path: Path) -> None:
    assert main(["plot", str(run_dir), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fitness.png").read_bytes().startswith(PNG)
    svg = (tmp_path / "fitness.svg").read_text()
    assert "<svg" in svg and "replication 1" in svg and "generation" in svg


def test_plot_defaults_to_run_dir_figs(run_dir: Path) -> None:
    assert main(["plot", str(run_dir)]) == 0
    assert (run_dir / "figs" / "fitness.png").is_file()


# --- replay ---------------------------------------------------------------------------------


def test_replay_writes_series_snapshots_and_gif(run_dir: Path, tmp_path: Path) -> None:
    from PIL import Image

    args = ["replay", str(run_dir), "--replication", "1", "--trial", "1", "--out", str(tmp_path)]
    assert main([*args, "--every", "10", "--no-progress"]) == 0
    for name in ("replay_r01_t01_series.png", "replay_r01_t01_snapshots.png"):
        assert (tmp_path / name).read_bytes().startswith(PNG), name
    with Image.open(tmp_path / "replay_r01_t01.gif") as gif:
        assert gif.n_frames == 4  # 40 steps, every 10th


def test_replay_of_a_genome_file(run_dir: Path, tmp_path: Path) -> None:
    genome = tmp_path / "g.npy"
    np.save(genome, np.load(run_dir / "rep_00" / "best_genomes.npy")[-1])
    argv = ["replay", str(run_dir), "--genome", str(genome), "--out", str(tmp_path), "--no-gif"]
    assert main(argv) == 0
    assert (tmp_path / "replay_g_t00_series.png").is_file()
    assert not list(tmp_path.glob("*.gif"))


# --- test positions -------------------------------------------------------------------------


def test_positions_writes_120_conditions(run_dir: Path, tmp_path: Path) -> None:
    argv = ["test", "positions", str(run_dir), "--replications", "0", "--out", str(tmp_path)]
    assert main([*argv, "--no-progress"]) == 0
    with open(tmp_path / "positions_rep_00.csv", newline="") as handle:
        reader = csv.DictReader(handle)
        assert tuple(reader.fieldnames or ()) == POSITION_COLUMNS
        rows = list(reader)
    assert len(rows) == 120
    assert {r["object"] for r in rows} == {"sphere", "cylinder"}
    assert len({(r["x_m"], r["y_m"]) for r in rows}) == 60
    xs = sorted({float(r["x_m"]) for r in rows})
    ys = sorted({float(r["y_m"]) for r in rows})
    assert len(xs) == 10 and len(ys) == 6
    assert xs[0] == pytest.approx(0.22) and xs[-1] == pytest.approx(0.38)
    assert ys[0] == pytest.approx(-0.10) and ys[-1] == pytest.approx(0.10)
    for r in rows:
        assert int(r["trials"]) == 2
        assert 0.0 <= float(r["grasp_rate"]) <= 1.0
        assert float(r["fitness"]) >= 0.0
    assert (tmp_path / "positions_rep_00.png").read_bytes().startswith(PNG)
    assert not (tmp_path / "positions_rep_01.csv").exists()


def test_position_condition_matches_a_direct_evaluation(run_dir: Path) -> None:
    """A condition's fitness is the Evaluator's on a config with that object position."""
    from prehension_rs.analysis import position_test

    run = open_run(run_dir, ["analysis.position_grid=[2, 1]"])
    genome = run.best_genome(0)
    rows = position_test(run.config, genome[None, :], progress=False)[0]
    assert len(rows) == 4
    xs, ys = position_grid(run.config)
    direct = Evaluator(
        resolve_config(
            dumps(
                {
                    **tiny_config(),
                    "scene": {"object_xy_m": [float(xs[1]), float(ys[0])]},
                    "trials": {
                        "count": 2,
                        "steps": 40,
                        "score_from_step": 20,
                        "objects": ["cylinder"],
                    },
                }
            )
        )
    ).evaluate(genome[None, :])[0]
    row = next(r for r in rows if r["ix"] == 1 and r["object"] == "cylinder")
    assert row["fitness"] == direct


# --- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize("command", [["plot"], ["replay"], ["test", "positions"]])
def test_missing_run_dir_is_one_line(
    command: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*command, str(tmp_path / "nope")]) == 2
    one_error_line(capsys, "does not exist")


def test_run_without_best_genome_and_without_config(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bare = tmp_path / "bare"
    (bare / "rep_00").mkdir(parents=True)
    assert main(["replay", str(bare)]) == 2
    one_error_line(capsys, "config.toml")
    (bare / "config.toml").write_text((run_dir / "config.toml").read_text())
    assert main(["replay", str(bare), "--replication", "0"]) == 2
    one_error_line(capsys, "best genome")
    assert main(["test", "positions", str(bare)]) == 2
    one_error_line(capsys, "best genome")
    assert main(["replay", str(run_dir), "--replication", "7"]) == 2
    one_error_line(capsys, "no replication 7")


def test_incompatible_config_bad_set_and_bad_trial(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Recurrence off makes genomes 25 genes shorter: the run's genomes do not fit.
    assert main(["replay", str(run_dir), "--set", "network.recurrent=false"]) == 2
    one_error_line(capsys, "incompatible config")
    assert main(["plot", str(run_dir), "--set", "sensors.tuch=false"]) == 2
    one_error_line(capsys, "tuch")
    assert main(["plot", str(run_dir), "--set", "sensors.touch=maybe"]) == 2
    one_error_line(capsys, "sensors.touch")
    assert main(["replay", str(run_dir), "--trial", "2", "--no-gif"]) == 2
    one_error_line(capsys, "--trial 2")
    bad = tmp_path / "bad.npy"
    np.save(bad, np.zeros(5, dtype=np.float32))
    assert main(["replay", str(run_dir), "--genome", str(bad)]) == 2
    one_error_line(capsys, "uint16")
    assert main(["test"]) == 2
    one_error_line(capsys, "positions")


def test_every_analysis_command_has_help(capsys: pytest.CaptureFixture[str]) -> None:
    for command in (["plot"], ["replay"], ["test"], ["test", "positions"]):
        assert main([*command, "--help"]) == 0
        assert "usage:" in capsys.readouterr().out


# --- ablations ------------------------------------------------------------------------------


def _config(**sections: dict[str, Any]) -> str:
    doc: dict[str, Any] = {"trials": {"count": 2, "steps": 60, "score_from_step": 30}}
    doc.update(sections)
    return resolve_config(dumps(doc))


def _record(config: str, seed: int = 3, trial: int = 0) -> dict[str, Any]:
    evaluator = Evaluator(config, 1)
    genome = np.random.default_rng(seed).integers(
        0, 1 << 16, size=evaluator.n_params, dtype=np.uint16
    )
    return evaluator.record(genome, trial)


def test_recurrence_off_drops_the_internal_block() -> None:
    on, off = _config(), _config(network={"recurrent": False})
    assert model_info(on)["n_params"] == 381
    assert model_info(off)["n_params"] == 356
    assert Evaluator(off, 1).n_params == 356
    assert "recurrent = false" in off


def test_touch_and_vision_off_zero_their_sensors() -> None:
    base = _record(_config())
    assert np.abs(base["sensors"][:, 0:3]).max() > 0  # vision sees the object
    no_vision = _record(_config(sensors={"vision": False}))
    assert np.all(no_vision["sensors"][:, 0:3] == 0)
    no_touch = _record(_config(sensors={"touch": False}))
    assert np.all(no_touch["sensors"][:, 15:21] == 0)
    # The other sensors still read the body.
    assert np.abs(no_touch["sensors"][:, 3:10]).max() > 0


def test_pd_arm_moves_differently_from_muscles() -> None:
    muscle = _record(_config())
    pd = _record(_config(arm={"actuator": "pd"}))
    assert muscle["joint_angles"].shape == pd["joint_angles"].shape
    # Same genome, same start posture: the arm joints follow another trajectory.
    assert np.abs(muscle["joint_angles"][1:, :7] - pd["joint_angles"][1:, :7]).max() > 1e-3


def test_stiff_fingers_are_the_same_as_compliant_ones_in_free_air() -> None:
    """Compliance only caps the servo's force: without contact the fingers move alike (the
    Rust test ``stiff_fingers_do_not_yield_on_an_obstacle`` shows the difference on one)."""
    compliant = _record(_config())
    stiff = _record(_config(hand={"compliant": False}))
    assert "compliant = false" in _config(hand={"compliant": False})
    np.testing.assert_allclose(
        compliant["joint_angles"][:, 7:], stiff["joint_angles"][:, 7:], atol=1e-6
    )
