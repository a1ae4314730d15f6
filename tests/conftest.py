"""Shared fixtures."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

TESTS_DIR = Path(__file__).resolve().parent


def tiny_config(**evolution: int) -> dict[str, dict[str, int]]:
    """A config small enough for tests: 2 short trials, 10 genomes, 4 generations."""
    evo = {
        "population": 10,
        "parents": 2,
        "copies_per_parent": 5,
        "generations": 4,
        "replications": 1,
        "seed": 7,
    }
    evo.update(evolution)
    return {"trials": {"count": 2, "steps": 40, "score_from_step": 20}, "evolution": evo}


@pytest.fixture
def tiny() -> dict[str, dict[str, int]]:
    return tiny_config()


def one_error_line(capsys: pytest.CaptureFixture[str], *needles: str) -> str:
    """The CLI's stderr: exactly one ``prehension-rs: error:`` line containing ``needles``."""
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("prehension-rs: error: "), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def without_wall(rows: list[dict[str, float]]) -> list[dict[str, float]]:
    """History rows without the measured wall time (the one column that may differ)."""
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in rows]


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """An uninterrupted run of tiny_config(generations=2)."""
    from prehension_rs import evolve

    out = tmp_path_factory.mktemp("reference") / "run"
    evolve(tiny_config(generations=2), out, progress=False, threads=1)
    return out


def spy_replay_titles(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The titles ``replay`` gives its time-series figures, collected as it draws them."""
    from prehension_rs import plots

    titles: list[str] = []
    draw = plots.plot_time_series

    def spy(record: Any, out_file: Any, **kwargs: Any) -> Path:
        titles.append(kwargs["title"])
        return draw(record, out_file, **kwargs)

    monkeypatch.setattr(plots, "plot_time_series", spy)
    return titles


class StopAt:
    """The local evaluator, interrupted (as by Ctrl-C or a kill: the generation under way is
    lost) in its ``stop_at``-th call; a ``backend`` for ``evolve``."""

    def __init__(self, config: Any, stop_at: int) -> None:
        from prehension_rs import Evaluator

        self._evaluator = Evaluator(config, 1)
        self.n_params = self._evaluator.n_params
        self.calls = 0
        self._stop_at = stop_at

    def evaluate_trials(self, genes: Any, bounds: Any = None, orders: Any = None) -> Any:
        self.calls += 1
        if self.calls == self._stop_at:
            raise KeyboardInterrupt
        return self._evaluator.evaluate_trials(genes, bounds=bounds, orders=orders)


def copy_run(reference: Path, tmp_path: Path) -> Path:
    """A copy of the run directory ``reference`` in ``tmp_path/run``, to damage."""
    run = tmp_path / "run"
    shutil.copytree(reference, run)
    return run


def set_field(column: str, value: str) -> Callable[[list[str]], None]:
    """An edit for :func:`edit_history_line`: the field of ``column`` set to ``value``."""
    from prehension_rs.run_dir.history import COLUMN

    def edit(fields: list[str]) -> None:
        fields[COLUMN[column]] = value

    return edit


def edit_history_line(run: Path, line: int, edit: Callable[[list[str]], None]) -> None:
    """Apply ``edit`` to the fields of line ``line`` (1-based, the header is line 1) of
    ``run/rep_00/history.csv``."""
    path = run / "rep_00" / "history.csv"
    lines = path.read_text().splitlines()
    fields = lines[line - 1].split(",")
    edit(fields)
    lines[line - 1] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
