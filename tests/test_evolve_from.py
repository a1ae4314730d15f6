"""A run started from another run's population (``evolve --from RUN_DIR``): generation 0
is that population, the origin is recorded in the run, and the run resumes bit for bit."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import StopAt, one_error_line, tiny_config, without_wall
from prehension_rs import Config, ConfigError, Evaluator, RunDirError, evolve
from prehension_rs._toml import dumps
from prehension_rs.cli import main
from prehension_rs.evolve import read_history

#: The new run's config differs from the source's (another finger speed), as in the
#: finger-speed experiment.
SEEDED: dict[str, Any] = tiny_config(generations=5, seed=11)
SEEDED["hand"] = {"max_velocity_rad_s": 0.30}


def history(out: Path) -> list[dict[str, float]]:
    return read_history(out / "rep_00" / "history.csv")


@pytest.fixture(scope="module")
def source(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("source") / "run"
    evolve(tiny_config(generations=3), out, progress=False)
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory, source: Path) -> Path:
    """SEEDED started from ``source``, uninterrupted."""
    out = tmp_path_factory.mktemp("seeded") / "run"
    evolve(SEEDED, out, progress=False, from_run=source)
    return out


def _stopped_run(out: Path, source: Path, stop_at: int) -> None:
    stopper = StopAt(Config(SEEDED).to_toml(), stop_at)
    evolve(SEEDED, out, progress=False, from_run=source, backend=lambda r, t: stopper)


def test_generation_0_is_the_source_population_and_the_origin_is_recorded(
    source: Path, reference: Path
) -> None:
    final = np.load(source / "rep_00" / "final_population.npy")
    np.testing.assert_array_equal(np.load(reference / "initial_population.npy"), final)
    record = json.loads((reference / "origin.json").read_text())
    assert record["from"] == str(source) and record["replication"] == 0
    assert record["source_generation"] == 2
    assert json.loads((reference / "summary.json").read_text())["from"] == record
    # Generation 0's best is the source's best genome, evaluated under the new config.
    best0 = np.load(reference / "rep_00" / "best_genomes.npy")[0]
    ours = Evaluator(Config(SEEDED), 1).evaluate(final)
    assert history(reference)[0]["best"] == ours.max()
    np.testing.assert_array_equal(best0, final[int(np.argmax(ours))])


def test_a_seeded_run_differs_from_a_random_start(tmp_path: Path, reference: Path) -> None:
    evolve(SEEDED, tmp_path / "random", progress=False)
    seeded = np.load(reference / "rep_00" / "best_genomes.npy")
    random = np.load(tmp_path / "random" / "rep_00" / "best_genomes.npy")
    assert not np.array_equal(seeded, random)


@pytest.mark.parametrize("stop_at", [1, 3])
def test_a_stopped_seeded_run_resumes_to_the_uninterrupted_one(
    tmp_path: Path, source: Path, reference: Path, stop_at: int
) -> None:
    """Stopped during generation 0 (no checkpoint yet: the resume must start from the saved
    population, not a random one) or later; resumed without --from."""
    out = tmp_path / "run"
    _stopped_run(out, source, stop_at)
    assert (out / "rep_00" / "checkpoint.npz").exists() == (stop_at > 1)
    summary = evolve(SEEDED, out, progress=False, resume=True)
    assert summary["complete"]
    assert without_wall(history(out)) == without_wall(history(reference))
    for name in ("best_genomes.npy", "final_population.npy", "final_fitness.npy"):
        assert (out / "rep_00" / name).read_bytes() == (reference / "rep_00" / name).read_bytes()
    with (
        np.load(out / "rep_00" / "checkpoint.npz") as a,
        np.load(reference / "rep_00" / "checkpoint.npz") as b,
    ):
        assert str(a["config_sha256"]) == str(b["config_sha256"])
        np.testing.assert_array_equal(a["population"], b["population"])


def test_resume_with_another_origin_or_a_changed_population_is_refused(
    tmp_path: Path, source: Path
) -> None:
    out = tmp_path / "run"
    _stopped_run(out, source, 3)
    with pytest.raises(RunDirError, match="replication 0 of"):
        evolve(SEEDED, out, progress=False, resume=True, from_run=tmp_path / "elsewhere")
    genes = np.load(out / "initial_population.npy")
    genes[0, 0] ^= 1
    np.save(out / "initial_population.npy", genes)
    with pytest.raises(RunDirError, match="SHA-256 differs"):
        evolve(SEEDED, out, progress=False, resume=True)


def test_a_fresh_start_without_from_removes_a_stale_origin(tmp_path: Path, source: Path) -> None:
    out = tmp_path / "run"
    _stopped_run(out, source, 1)  # stopped in generation 0: nothing to keep
    (out / "summary.json").unlink()  # as a kill leaves it
    assert (out / "origin.json").exists()
    evolve(SEEDED, out, progress=False)
    assert not (out / "origin.json").exists()
    assert not (out / "initial_population.npy").exists()
    assert "from" not in json.loads((out / "summary.json").read_text())


def test_a_source_that_does_not_fit_is_one_line_and_nothing_is_written(
    tmp_path: Path, source: Path
) -> None:
    bigger = {
        **SEEDED,
        "evolution": {**SEEDED["evolution"], "population": 20, "copies_per_parent": 10},
    }
    with pytest.raises(RunDirError, match=r"shape \(10, \d+\).*needs uint16 genes of shape \(20,"):
        evolve(bigger, tmp_path / "a", progress=False, from_run=source)
    with pytest.raises(RunDirError, match="no population for replication 4"):
        evolve(SEEDED, tmp_path / "b", progress=False, from_run=source, from_replication=4)
    with pytest.raises(RunDirError, match=r"no config\.toml"):
        evolve(SEEDED, tmp_path / "c", progress=False, from_run=tmp_path)
    with pytest.raises(ConfigError, match="only used with from_run"):
        evolve(SEEDED, tmp_path / "d", progress=False, from_replication=1)
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_huge_header_is_refused_before_anything_is_allocated(
    tmp_path: Path, source: Path
) -> None:
    fake = tmp_path / "src"
    (fake / "rep_00").mkdir(parents=True)
    (fake / "config.toml").write_text((source / "config.toml").read_text())
    (fake / "rep_00" / "history.csv").write_text((source / "rep_00" / "history.csv").read_text())
    header = {"descr": "<u2", "fortran_order": False, "shape": (10**12, 381)}
    with open(fake / "rep_00" / "final_population.npy", "wb") as handle:
        np.lib.format.write_array_header_1_0(handle, header)
    with pytest.raises(RunDirError, match=r"shape \(1000000000000, 381\)"):
        evolve(SEEDED, tmp_path / "out", progress=False, from_run=fake)


def test_cli_from_replication_needs_from(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = tmp_path / "tiny.toml"
    config.write_text(dumps(SEEDED))
    code = main(
        ["evolve", "--config", str(config), "--out", str(tmp_path / "o"), "--from-replication", "1"]
    )
    assert code == 2
    one_error_line(capsys, "--from-replication", "--from RUN_DIR")
