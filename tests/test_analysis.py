"""Analysis commands on a tiny run (plot, replay, test positions, test objects), their bad
input, how replays draw each object, and the ablation switches (each changes what it
should)."""

from __future__ import annotations

import csv
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import one_error_line, spy_replay_titles, tiny_config
from prehension_rs import Config, Evaluator, evolve, model_info
from prehension_rs._toml import dumps, loads
from prehension_rs.analysis import (
    OBJECT_COLUMNS,
    POSITION_COLUMNS,
    SIZE_COLUMNS,
    best_replication,
    object_specs,
    object_test,
    open_run,
    position_grid,
    replay_trial,
    trial_objects,
)
from prehension_rs.cli import main
from prehension_rs.viz.gltf import OBJECT_NODE, read_glb

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("analysis") / "run"
    evolve(tiny_config(generations=3, replications=2), out, progress=False, threads=2)
    return out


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


def test_replay_trial_records_the_best_replications_genome(run_dir: Path, tmp_path: Path) -> None:
    """Issue 14 item 5: the analysis behind ``replay`` (which genome, which object, the
    recording) is ``analysis.replay_trial``; the CLI only prints and draws it."""
    run = open_run(run_dir)
    best = best_replication(run)
    finals = [float(run.history(r)["best"][-1]) for r in run.replications]
    assert finals[best] == max(finals)
    replay = replay_trial(run, 1)
    assert (replay.label, replay.trial, replay.object_kind) == (f"r{best:02d}", 1, "cylinder")
    assert replay.object == trial_objects(run.config)[1]
    direct = Evaluator(run.config, 1).record(run.best_genome(best), 1)
    assert np.asarray(replay.record["joint_angles"]).tobytes() == (
        np.asarray(direct["joint_angles"]).tobytes()
    )
    other = 1 - best
    assert replay_trial(run, 0, replication=other).label == f"r{other:02d}"
    np.save(tmp_path / "mine.npy", run.best_genome(other))
    from_file = replay_trial(run, 0, genome_file=tmp_path / "mine.npy")
    assert from_file.label == "mine"
    assert from_file.record["outcome"] == replay_trial(run, 0, replication=other).record["outcome"]


def test_replay_writes_series_snapshots_gif_and_glb(run_dir: Path, tmp_path: Path) -> None:
    from PIL import Image

    args = ["replay", str(run_dir), "--replication", "1", "--trial", "1", "--out", str(tmp_path)]
    assert main([*args, "--every", "10", "--no-progress"]) == 0
    for name in ("replay_r01_t01_series.png", "replay_r01_t01_snapshots.png"):
        assert (tmp_path / name).read_bytes().startswith(PNG), name
    with Image.open(tmp_path / "replay_r01_t01.gif") as gif:
        assert gif.n_frames == 4  # 40 steps, every 10th
    doc, _ = read_glb(tmp_path / "replay_r01_t01.glb")
    assert OBJECT_NODE in {node["name"] for node in doc["nodes"]}
    (animation,) = doc["animations"]
    times = doc["accessors"][animation["samplers"][0]["input"]]
    assert times["count"] == 40


def test_replay_of_a_genome_file(run_dir: Path, tmp_path: Path) -> None:
    genome = tmp_path / "g.npy"
    np.save(genome, np.load(run_dir / "rep_00" / "best_genomes.npy")[-1])
    argv = ["replay", str(run_dir), "--genome", str(genome), "--out", str(tmp_path), "--no-gif"]
    assert main([*argv, "--trial", "0"]) == 0
    assert (tmp_path / "replay_g_t00_series.png").is_file()
    assert (tmp_path / "replay_g_t00.glb").read_bytes().startswith(b"glTF")
    assert not list(tmp_path.glob("*.gif"))


def test_replay_glb_error_is_one_line(
    run_dir: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    from prehension_rs.errors import GltfError
    from prehension_rs.viz import gltf

    def refuse(*args: Any, **kwargs: Any) -> Path:
        raise GltfError("the record holds non-finite object poses (a diverged trial?)")

    monkeypatch.setattr(gltf, "write_glb", refuse)
    argv = ["replay", str(run_dir), "--out", str(tmp_path), "--no-gif"]
    assert main(argv) == 2
    one_error_line(capsys, "non-finite object poses")


BOX = '{ name = "brick", shape = "box", size_m = [0.03, 0.04, 0.05] }'


def test_replay_of_a_test_object(run_dir: Path, tmp_path: Path) -> None:
    """--set scene.test_object replaces the trial's object in the title and in the glTF."""
    argv = ["replay", str(run_dir), "--replication", "0", "--out", str(tmp_path), "--no-gif"]
    assert main([*argv, "--set", f"scene.test_object={BOX}"]) == 0
    assert (tmp_path / "replay_r00_t00_snapshots.png").read_bytes().startswith(PNG)
    doc, _ = read_glb(tmp_path / "replay_r00_t00.glb")
    mesh = next(m for m in doc["meshes"] if m["name"] == OBJECT_NODE)
    position = doc["accessors"][mesh["primitives"][0]["attributes"]["POSITION"]]
    np.testing.assert_allclose(position["max"], [0.015, 0.02, 0.025], atol=1e-6)
    np.testing.assert_allclose(position["min"], [-0.015, -0.02, -0.025], atol=1e-6)


def _drawn_extent(shape: str, size: list[float]) -> list[float]:
    """The world-axis extent of an object resting as the simulation starts it."""
    if shape == "sphere":
        return [2 * size[0]] * 3
    if shape == "cylinder":  # upright
        return [2 * size[0], 2 * size[0], size[1]]
    if shape == "capsule":  # lying along y
        return [2 * size[0], size[1], 2 * size[0]]
    if shape == "ellipsoid":
        return [2 * v for v in size]
    return list(size)


#: The default ``[analysis] test_objects``, in order (their sizes come from the config).
TEST_OBJECT_NAMES = [
    "small sphere",
    "large sphere",
    "thin cylinder",
    "wide cylinder",
    "tall cylinder",
    "box",
    "capsule",
    "ellipsoid",
]


def paper_or_test_object(name: str) -> dict[str, Any]:
    """The paper's sphere or cylinder (as the scene sizes them), or a default test object."""
    scene = loads(Config().to_toml())["scene"]
    if name == "sphere":
        return {"name": name, "shape": name, "size_m": [scene["sphere_radius_m"]]}
    if name == "cylinder":
        size = [scene["cylinder_radius_m"], scene["cylinder_height_m"]]
        return {"name": name, "shape": name, "size_m": size}
    return next(o for o in object_specs(Config().to_toml()) if o["name"] == name)


@pytest.mark.parametrize("name", ["sphere", "cylinder", *TEST_OBJECT_NAMES])
def test_replay_draws_each_object_resting_on_the_table(name: str) -> None:
    """Regression: replays drew the cylinder along its body's z, lying on its side, while
    Rapier's cylinder lies along its body's y and the body starts turned to stand upright.
    At the first step every drawn object spans its sizes along the right world axes and
    sits on the table top."""
    from prehension_rs.viz.animation import _object_style
    from prehension_rs.viz.geometry import _object_surface

    obj = paper_or_test_object(name)
    trials = {"count": 2, "steps": 3, "score_from_step": 1}
    scene: dict[str, Any] = {}
    if name not in ("sphere", "cylinder"):
        scene["test_object"] = obj
    config = Config({"trials": trials, "scene": scene}).to_toml()
    trial = 1 if obj["name"] == "cylinder" else 0
    evaluator = Evaluator(config, 1)
    record = evaluator.record(np.zeros(evaluator.n_params, dtype=np.uint16), trial)
    resolved = loads(config)["scene"]
    style = _object_style(obj["name"], resolved)
    assert (style["shape"], style["size_m"]) == (obj["shape"], pytest.approx(obj["size_m"]))
    surface = _object_surface(record["object_pose"][0], style["shape"], style["size_m"])
    points = surface.reshape(-1, 3)
    extent = points.max(axis=0) - points.min(axis=0)
    # 3 mm: the 9 cm tall cylinder rocks by ~1 degree in its first step as the stiff (300 Hz)
    # contacts settle, which widens its footprint by 2 mm; lying on its side it would be 5 cm
    # off.
    np.testing.assert_allclose(extent, _drawn_extent(obj["shape"], obj["size_m"]), atol=3e-3)
    assert points[:, 2].min() == pytest.approx(resolved["table_top_z_m"], abs=1.5e-3)


def test_replay_frames_the_robot_when_the_object_falls_off_the_table() -> None:
    """Regression: an object knocked off the table falls without end (no floor), and the
    snapshots were scaled to include it at z = -8 m, the robot a speck in a corner. Now both
    views stay around the robot (within 1.5 m of the shoulder), at one scale on all three
    axes, with the table top in view; the object is left out once far away, and a note says
    when it left. A trial whose object stays on the table has it in view and no note."""
    import matplotlib.pyplot as plt

    from prehension_rs import plots
    from prehension_rs.viz.animation import _object_style

    trials = {"count": 2, "steps": 40, "score_from_step": 20}
    config = Config({"trials": trials}).to_toml()
    scene = loads(config)["scene"]
    evaluator = Evaluator(config, 1)
    record = evaluator.record(np.zeros(evaluator.n_params, dtype=np.uint16), 0)
    shoulder = record["link_poses"][0, 0, :3]
    resting = record["object_pose"].copy()
    fallen = dict(record, object_pose=resting.copy())
    fallen["object_pose"][20:, 0] += np.linspace(0.0, 2.0, 20)  # knocked forward,
    fallen["object_pose"][20:, 2] = np.linspace(resting[20, 2], -8.0, 20)  # then down

    for rec, falls in ((fallen, True), (record, False)):
        fig = plots.snapshot_figure(rec, object_kind="sphere", scene=scene, title="t")
        try:
            notes = [text.get_text() for text in fig.texts]
            assert any("object left the table at t = " in n for n in notes) == falls, notes
            for ax in fig.axes[:2]:
                lo, hi = np.array([ax.get_xlim(), ax.get_ylim(), ax.get_zlim()]).T
                assert np.all(np.abs(lo - shoulder) < 1.5) and np.all(np.abs(hi - shoulder) < 1.5)
                assert lo[2] < scene["table_top_z_m"] < hi[2]
                assert np.all(lo <= resting[0, :3]) and np.all(resting[0, :3] <= hi)
                # Equal aspect: the drawn box is proportional to the limits.
                box = np.asarray(ax.get_box_aspect())
                np.testing.assert_allclose(box / box[0], (hi - lo) / (hi - lo)[0], rtol=1e-6)
        finally:
            plt.close(fig)
    near = plots.object_near(fallen, scene["table_top_z_m"])
    assert near[:20].all() and not near[-1]
    # The GIF's view is the snapshots' "hand" view.
    lo, hi = plots.trial_views(fallen, scene, _object_style("sphere", scene))["hand"]
    assert np.all(np.abs(lo - shoulder) < 1.5) and np.all(np.abs(hi - shoulder) < 1.5)


# --- test positions -------------------------------------------------------------------------


def test_positions_writes_120_conditions(run_dir: Path, tmp_path: Path) -> None:
    argv = ["test", "positions", str(run_dir), "--replication", "0", "--out", str(tmp_path)]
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
    for name in ("held_trials", "held_rate", "longest_grasp_run", "min_distance_m"):
        assert name in POSITION_COLUMNS
    for r in rows:
        assert int(r["trials"]) == 2
        assert 0.0 <= float(r["grasp_rate"]) <= 1.0
        assert float(r["fitness"]) >= 0.0
        assert 0 <= int(r["held_trials"]) <= 2
        assert float(r["held_rate"]) == int(r["held_trials"]) / 2
        assert 0 <= int(r["longest_grasp_run"]) <= 20
        assert float(r["min_distance_m"]) > 0.0
    assert (tmp_path / "positions_rep_00.png").read_bytes().startswith(PNG)
    # PNG and SVG, as test objects writes them (issue 24).
    svg = (tmp_path / "positions_rep_00.svg").read_text()
    assert "<svg" in svg and "held rate" in svg
    assert not (tmp_path / "positions_rep_01.csv").exists()


def test_position_condition_matches_a_direct_evaluation(run_dir: Path) -> None:
    """A condition's fitness is the Evaluator's on a config with that object position."""
    from prehension_rs.analysis import position_test

    run = open_run(run_dir, ["analysis.position_grid=[2, 1]"])
    genome = run.best_genome(0)
    rows = position_test(run.config, genome[None, :], progress=False)[0]
    assert len(rows) == 4
    xs, ys = position_grid(run.config)
    details = Evaluator(
        Config(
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
        ).to_toml()
    ).evaluate_trials(genome[None, :])
    row = next(r for r in rows if r["ix"] == 1 and r["object"] == "cylinder")
    assert row["fitness"] == details["total"][0]
    assert row["held_trials"] == int(details["held"][0].sum())
    assert row["held_rate"] == float(details["held"][0].mean())
    assert row["longest_grasp_run"] == int(details["longest_grasp_run"][0].max())
    assert row["min_distance_m"] == float(details["min_distance_m"][0].min())
    assert 0.0 < row["min_distance_m"] < 0.5


# --- test objects ---------------------------------------------------------------------------


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        assert tuple(reader.fieldnames or ()) == OBJECT_COLUMNS
        return list(reader)


def test_objects_writes_8_objects_x_trials(run_dir: Path, tmp_path: Path) -> None:
    from PIL import Image

    argv = ["test", "objects", str(run_dir), "--replications", "1", "--out", str(tmp_path)]
    assert main([*argv, "--no-progress", "--threads", "2"]) == 0
    rows = read_csv(tmp_path / "objects_rep_01.csv")
    assert len(rows) == 8 * 2  # the tiny config has 2 trials
    assert list(dict.fromkeys(r["object"] for r in rows)) == TEST_OBJECT_NAMES
    for r in rows:
        spec = paper_or_test_object(r["object"])
        assert r["group"] == "test"
        assert r["shape"] == spec["shape"]
        # Numbers, one column per size (issue 24), not a JSON list in one cell.
        sizes = [float(r[k]) for k in SIZE_COLUMNS if r[k] != ""]
        assert sizes == pytest.approx(spec["size_m"])
        assert all(r[k] == "" for k in SIZE_COLUMNS[len(spec["size_m"]) :])
        assert (int(r["grasp_steps"]) > 0) == (r["grasped"] == "True")
        assert 0 <= int(r["longest_grasp_run"]) <= int(r["grasp_steps"])
        held = int(r["longest_grasp_run"]) >= 100 and r["grasped_at_end"] == "True"
        assert r["held"] == str(held)
        assert float(r["min_distance_m"]) > 0.0
        assert 0.0 <= float(r["fitness"]) <= 0.5  # a trial's share of F, 2 trials
    assert [int(r["trial"]) for r in rows] == [0, 1] * 8
    assert {r["shape"] for r in rows} == {"sphere", "cylinder", "box", "capsule", "ellipsoid"}
    training = read_csv(tmp_path / "objects_rep_01_training.csv")
    assert [(r["group"], r["object"], r["trial"]) for r in training] == [
        ("training", "sphere", "0"),
        ("training", "cylinder", "1"),
    ]
    png = tmp_path / "objects_rep_01.png"
    assert png.read_bytes().startswith(PNG)
    with Image.open(png) as image:
        image.verify()
    svg = (tmp_path / "objects_rep_01.svg").read_text()
    assert "<svg" in svg and "grasp rate" in svg and "tall cylinder" in svg
    assert "held rate" in svg
    assert not (tmp_path / "objects_rep_00.csv").exists()


def test_object_rows_match_a_direct_evaluation(run_dir: Path) -> None:
    """An object's rows are the Evaluator's trials on a config with that test object, and
    the training rows are the run's own trials."""
    cube = '[{ name = "cube", shape = "box", size_m = [0.04, 0.04, 0.04] }]'
    run = open_run(run_dir, [f"analysis.test_objects={cube}"])
    genomes = np.stack([run.best_genome(0), run.best_genome(1)])
    rows = object_test(run.config, genomes, progress=False)
    assert [len(r) for r in rows] == [4, 4]  # 1 object x 2 trials + 2 training trials
    doc = run.config.to_dict()
    doc["scene"]["test_object"] = {"name": "cube", "shape": "box", "size_m": [0.04] * 3}
    direct = Evaluator(Config(doc), 1).evaluate_trials(genomes)
    own = Evaluator(run.config, 1).evaluate_trials(genomes)
    for k in range(2):
        assert [r["group"] for r in rows[k]] == ["test", "test", "training", "training"]
        assert [r["fitness"] for r in rows[k][:2]] == list(direct["fitness"][k])
        assert [r["grasp_steps"] for r in rows[k][:2]] == list(direct["grasp_steps"][k])
        for key in ("longest_grasp_run", "grasped_at_end", "held", "min_distance_m"):
            assert [r[key] for r in rows[k][:2]] == list(direct[key][k]), key
            assert [r[key] for r in rows[k][2:]] == list(own[key][k]), key
        assert [r["fitness"] for r in rows[k][2:]] == list(own["fitness"][k])
        assert sum(r["fitness"] for r in rows[k][:2]) == pytest.approx(direct["total"][k])


# --- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "command", [["plot"], ["replay"], ["test", "positions"], ["test", "objects"]]
)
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
    assert main(["test", "objects", str(bare)]) == 2
    one_error_line(capsys, "best genome")
    assert main(["test", "objects", str(bare / "rep_00")]) == 2
    one_error_line(capsys, "config.toml")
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
    one_error_line(capsys, "positions or objects")


@pytest.mark.parametrize(
    ("setting", "needle"),
    [
        ('scene.test_object={ name = "c", shape = "cone", size_m = [0.02] }', "cone"),
        ('scene.test_object={ name = "b", shape = "box", size_m = [0.03, 0.04] }', "3 sizes"),
        ('scene.test_object={ name = "s", shape = "sphere", size_m = [2.0] }', "size_m[0]"),
        ('scene.test_object={ shape = "sphere", size_m = [0.02] }', "name"),
        ('analysis.test_objects=[{ name = "b", shape = "box", size_m = [0.03] }]', "3 sizes"),
        (
            'analysis.test_objects=[{ name = "a", shape = "sphere", size_m = [0.02] }, '
            '{ name = "a", shape = "sphere", size_m = [0.03] }]',
            "more than one object",
        ),
        ("analysis.test_objects=[]", "empty"),
    ],
)
def test_bad_test_object_is_one_line(
    setting: str, needle: str, run_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["test", "objects", str(run_dir), "--no-progress", "--set", setting]
    assert main(argv) == 2
    one_error_line(capsys, needle)


def test_every_analysis_command_has_help(capsys: pytest.CaptureFixture[str]) -> None:
    for command in (["plot"], ["replay"], ["test"], ["test", "positions"], ["test", "objects"]):
        assert main([*command, "--help"]) == 0
        assert "usage:" in capsys.readouterr().out
    assert main(["replay", "--help"]) == 0
    assert ".glb" in capsys.readouterr().out


# --- ablations ------------------------------------------------------------------------------


def _config(**sections: dict[str, Any]) -> str:
    doc: dict[str, Any] = {"trials": {"count": 2, "steps": 60, "score_from_step": 30}}
    doc.update(sections)
    return Config(doc).to_toml()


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


def test_stiff_fingers_are_the_stiff_servo() -> None:
    """``hand.compliant = false`` reaches the evaluation: the same genome moves the hand in
    both, and not identically: under this genome's flailing arm the two hands end up about
    0.3 degrees apart (7 in the single multibody, whose fingers couple through all 27 DOFs).
    (With the arm held still the two hands close
    alike to within a degree: the Rust test
    ``stiff_and_compliant_fingers_close_alike_in_free_air``; under a load the
    stiff one does not yield: ``a_stiff_finger_does_not_yield_where_a_compliant_one_does``.)"""
    compliant = _record(_config())
    stiff = _record(_config(hand={"compliant": False}))
    assert "compliant = false" in _config(hand={"compliant": False})
    hand_c, hand_s = compliant["joint_angles"][:, 7:], stiff["joint_angles"][:, 7:]
    assert np.abs(hand_c).max() > np.radians(5.0)  # the hand did move
    assert np.abs(hand_s).max() > np.radians(5.0)
    assert np.abs(hand_c - hand_s).max() > np.radians(0.1)


# --- hold metrics in the figures ------------------------------------------------------------


def test_replay_title_gives_the_trials_grasp_steps_longest_run_and_held(
    run_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    titles = spy_replay_titles(monkeypatch)
    argv = ["replay", str(run_dir), "--replication", "1", "--trial", "1", "--out", str(tmp_path)]
    assert main([*argv, "--no-gif"]) == 0
    run = open_run(run_dir)
    details = Evaluator(run.config, 1).evaluate_trials(run.best_genome(1)[None, :])
    steps, longest = details["grasp_steps"][0, 1], details["longest_grasp_run"][0, 1]
    held = "yes" if details["held"][0, 1] else "no"
    (title,) = titles
    assert title.endswith(f"; grasp {steps} steps, longest run {longest}, held {held}"), title


def object_rows(held: list[bool]) -> list[dict[str, Any]]:
    """Object-test rows of one object, every trial grasped, ``held`` as given."""
    return [
        {
            "group": "test",
            "object": "cube",
            "shape": "box",
            "size_m": [0.04, 0.04, 0.04],
            "trial": t,
            "fitness": 0.1,
            "grasp_steps": 150,
            "grasped": True,
            "longest_grasp_run": 120 if h else 30,
            "grasped_at_end": h,
            "held": h,
            "min_distance_m": 0.01,
            "final_height_m": 0.05,
            "fell": False,
            "diverged": False,
        }
        for t, h in enumerate(held)
    ]


def test_the_objects_chart_has_a_held_rate_bar(tmp_path: Path) -> None:
    from prehension_rs import plots

    (svg_path,) = plots.plot_objects(
        object_rows([True, False, False, False]), tmp_path, "o", title="t", formats=("svg",)
    )
    svg = svg_path.read_text()
    assert "held rate" in svg
    # Bar labels (matplotlib keeps each text in a comment): grasp rate 1.00, held rate 0.25,
    # F = 4 trials x 0.1.
    labels = re.findall(r"<!-- (\d\.\d\d) -->", svg)
    assert labels == ["1.00", "0.25", "0.40"]


def test_the_positions_map_has_a_held_rate_panel(tmp_path: Path) -> None:
    from prehension_rs import plots

    xs, ys = np.array([0.25, 0.30]), np.array([0.0])
    rows = [
        {
            "ix": ix,
            "iy": 0,
            "x_m": xs[ix],
            "y_m": 0.0,
            "object": "sphere",
            "grasp_rate": g,
            "held_rate": h,
        }
        for ix, (g, h) in enumerate([(1.0, 0.5), (0.5, 0.0)])
    ]
    svg = plots.plot_positions(rows, xs, ys, tmp_path / "p.svg", title="t").read_text()
    assert "sphere: grasp rate" in svg and "sphere: held rate" in svg
    assert "fraction of trials that held the object" in svg
