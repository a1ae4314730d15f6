"""The best finished replications of a run (``campaign.best_finished``) and the paper's
side-by-side figures of them: ``test positions --best N`` (Figure 7) and ``test objects
--best N`` (Figure 9)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import StopAt, one_error_line, tiny_config
from prehension_rs import Config, Evaluator, evolve
from prehension_rs.analysis import object_test, open_run
from prehension_rs.campaign import best_finished
from prehension_rs.cli import main
from prehension_rs.errors import RunDirError
from prehension_rs.viz import best as best_figures
from prehension_rs.viz.figures import object_rates

CONFIG = tiny_config(generations=2, replications=3)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three replications of two generations; the third stopped after its first."""
    out = tmp_path_factory.mktemp("best") / "run"
    stopper = StopAt(Config(CONFIG), stop_at=6)
    evolve(CONFIG, out, progress=False, backend=lambda config, threads: stopper)
    return out


def _generations(run_dir: Path, rep: int) -> int:
    return len((run_dir / f"rep_{rep:02d}" / "history.csv").read_text().splitlines()) - 1


def test_the_fixture_has_two_finished_replications_and_one_unfinished(run_dir: Path) -> None:
    assert [_generations(run_dir, rep) for rep in range(3)] == [2, 2, 1]


def test_best_finished_ranks_the_finished_by_f_evaluated_again(run_dir: Path) -> None:
    run = open_run(run_dir)
    genes = np.stack([run.best_genome(rep) for rep in (0, 1)])
    again = Evaluator(Config(CONFIG), 1).evaluate_trials(genes)
    expected = sorted(
        (
            {
                "replication": rep,
                "f_again": float(again["total"][i]),
                "held": int(again["held"][i].sum()),
                "genome": genes[i].tolist(),
            }
            for i, rep in enumerate((0, 1))
        ),
        key=lambda r: (-r["f_again"], -r["held"], r["replication"]),
    )

    def plain(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
        return [{**row, "genome": row["genome"].tolist()} for row in rows]

    assert plain(best_finished(run, 3, threads=1)) == expected
    assert plain(best_finished(run, 1, threads=2)) == expected[:1]


def test_best_finished_needs_a_finished_replication(tmp_path: Path) -> None:
    out = tmp_path / "run"
    stopper = StopAt(Config(CONFIG), stop_at=2)
    evolve(CONFIG, out, progress=False, backend=lambda config, threads: stopper)
    assert _generations(out, 0) == 1
    with pytest.raises(RunDirError, match="no finished replication"):
        best_finished(open_run(out), 3)
    assert main(["test", "objects", str(out), "--best", "3", "--out", str(tmp_path / "f")]) == 2


def test_cli_objects_best_tests_the_ranked_replications(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ranked = best_finished(open_run(run_dir), 7, threads=1)
    out = tmp_path / "figs"
    argv = ["test", "objects", str(run_dir), "--best", "7", "--threads", "1", "--no-progress"]
    assert main([*argv, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    first = printed.splitlines()[0]
    assert first.startswith("the 2 best finished replications (7 asked), by F re-evaluated: ")
    assert first.index(f"replication {ranked[0]['replication']}:") < first.index(
        f"replication {ranked[1]['replication']}:"
    )
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [
            f"objects_rep_{r['replication']:02d}{s}"
            for r in ranked
            for s in (".csv", "_training.csv", ".png", ".svg")
        ]
        + ["objects_best.png", "objects_best.svg"]
    )
    assert not (out / "objects_rep_02.csv").exists()


def test_cli_positions_best_draws_one_column_per_replication(
    run_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    drawn: list[Any] = []

    def keep(fig: Any, out: Path, stem: str, formats: Any) -> list[Path]:
        drawn.append(fig)
        return [out / f"{stem}.png"]

    monkeypatch.setattr(best_figures, "_save", keep)
    argv = ["test", "positions", str(run_dir), "--best", "1", "--threads", "1", "--no-progress"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    (fig,) = drawn
    ranked = best_finished(open_run(run_dir), 1, threads=1)
    maps = [ax for ax in fig.axes if ax.get_images()]
    # One column (the best replication), one row per object: sphere over cylinder.
    assert [ax.get_title() for ax in maps] == [
        f"replication {ranked[0]['replication']}: F {ranked[0]['f_again']:.3f}, "
        f"held {ranked[0]['held']}/2\n{obj}"
        for obj in ("sphere", "cylinder")
    ]


def test_best_objects_bars_are_each_replications_held_rates(
    run_dir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = open_run(run_dir)
    rows = object_test(run.config, np.stack([run.best_genome(rep) for rep in (1, 0)]), threads=1)
    drawn: list[Any] = []
    monkeypatch.setattr(best_figures, "_save", lambda fig, *a: drawn.append(fig) or [])
    best_figures.plot_best_objects(rows, ["one", "zero"], "unused", "objects_best", title="t")
    (fig,) = drawn
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["one", "zero"]
    heights = [bar.get_height() for bars in ax.containers for bar in bars]
    n_objects = len(object_rates(rows[0])[0])
    assert n_objects == 10
    assert heights == object_rates(rows[0])[2] + object_rates(rows[1])[2]


def test_best_figures_refuse_mismatched_names() -> None:
    with pytest.raises(ValueError, match="one name per replication"):
        best_figures.plot_best_objects([[]], [], "unused", "x", title="t")
    with pytest.raises(ValueError, match="one name per replication"):
        best_figures.plot_best_positions([], [], np.zeros(1), np.zeros(1), "unused", "x", title="t")


def test_best_excludes_replication(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["test", "objects", str(run_dir), "--best", "2", "--replication", "0"]
    assert main([*argv, "--out", str(tmp_path)]) == 2
    one_error_line(capsys, "--best", "--replication")
    assert not any(tmp_path.iterdir())
