"""``prehension-rs report RUN_DIR``: one self-contained HTML file per run, checked without a
browser (tests/test_report_browser.py loads it in one)."""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

import numpy as np
import pytest

from conftest import one_error_line, tiny_config
from prehension_rs import Config, Evaluator, evolve, model_info
from prehension_rs._toml import dumps
from prehension_rs.analysis import best_replication, open_run
from prehension_rs.campaign import format_behaviour_markdown, format_markdown, replication_table
from prehension_rs.cli import main
from prehension_rs.config import preset_text
from prehension_rs.demo import trial_table
from prehension_rs.report import CSP, config_differences, run_report


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("report") / "run"
    evolve(tiny_config(generations=3, replications=2), out, progress=False, threads=1)
    return out


@pytest.fixture(scope="module")
def page(run_dir: Path) -> str:
    return run_report(run_dir, threads=1)


def embedded_trace(text: str) -> dict:
    found = re.search(r'<script id="trace" type="application/json">(.*?)</script>', text, re.S)
    assert found is not None
    return json.loads(found.group(1))


def test_the_tables_are_the_table_command_and_the_champions_trials(
    run_dir: Path, page: str
) -> None:
    run = open_run(run_dir)
    table = replication_table(run, threads=1)
    for markdown, cls in (
        (format_markdown(table), "replications"),
        (format_behaviour_markdown(table), "behaviour"),
    ):
        html_table = page.split(f'<table class="{cls}">')[1].split("</table>")[0]
        for line in markdown.splitlines()[2:4]:
            cells = [c.strip() for c in line.strip("|").split("|")]
            for cell in cells:
                assert f">{cell}</td>" in html_table, cell
        assert html.escape(markdown.splitlines()[-1]) in page
    rows = trial_table(run.config, run.best_genome(best_replication(run)), threads=1)
    trials = page.split('<table class="trials">')[1].split("</table>")[0]
    assert trials.count("<tr>") == 1 + len(rows) == 3
    for row in rows:
        assert f">{row['strategy']}</td>" in trials and f">{row['trial_f']}</td>" in trials


def test_the_page_fetches_nothing_and_embeds_one_trace_per_step(run_dir: Path, page: str) -> None:
    assert f'<meta http-equiv="Content-Security-Policy" content="{CSP}">' in page
    assert "default-src 'none'" in CSP and "connect-src" not in CSP
    links = re.findall(r'\b(?:src|href)\s*=\s*"([^"]*)"', page)
    assert links and all(link.startswith("data:image/png;base64,") for link in links)
    assert not re.search(r"(?:src|href)\s*=\s*['\"]?\s*(?:https?:|//)", page)
    trace = embedded_trace(page)
    steps = tiny_config()["trials"]["steps"]
    assert len(trace["time_s"]) == len(trace["link_poses"]) == len(trace["object_pose"]) == steps
    run = open_run(run_dir)
    genome = run.best_genome(best_replication(run))
    record = Evaluator(run.config, 1).record(genome, trace["trial"])
    assert len(trace["links"]) == len(record["link_names"]) == len(trace["link_poses"][0]) // 7
    np.testing.assert_allclose(
        np.asarray(trace["link_poses"]).reshape(steps, -1, 7), record["link_poses"], atol=5e-5
    )
    info = model_info(run.config)["links"]
    assert [len(link["shapes"]) for link in trace["links"]] == [len(i["shapes"]) for i in info]
    assert sum(len(link["shapes"]) for link in trace["links"]) > 20
    assert trace["grasped"] == [int(g) for g in record["grasp"]]


def test_config_differences_name_the_keys_against_the_nearest_preset(run_dir: Path) -> None:
    preset, diff = config_differences(open_run(run_dir).config)
    assert preset == "paper"
    keys = {key: (mine, theirs) for key, mine, theirs in diff}
    assert keys["evolution.population"] == (10, 100)
    assert keys["trials.count"] == (2, 18)
    assert "physics.control_dt_s" not in keys
    assert config_differences(Config(preset_text("quick")).to_toml()) == ("quick", [])


def test_cli_report_writes_the_file(run_dir: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "r.html"
    argv = ["report", str(run_dir), "--out", str(out), "--replication", "1", "--trial", "0"]
    assert main([*argv, "--threads", "1"]) == 0
    assert capsys.readouterr().out.startswith(f"wrote {out} (")
    text = out.read_text("utf-8")
    assert "replication 1's best genome, trial 0 (" in text
    assert embedded_trace(text)["trial"] == 0


def test_cli_report_set_re_evaluates_under_the_override(
    run_dir: Path, tmp_path: Path, capsys
) -> None:
    """``--set`` is ``table --set``: the tables and the config section use the override."""
    out = tmp_path / "r.html"
    argv = ["report", str(run_dir), "--out", str(out), "--threads", "1"]
    assert main([*argv, "--set", "trials.grasp_rule=with_hand"]) == 0
    text = out.read_text("utf-8")
    assert "trials.grasp_rule" in text and "with_hand" in text
    assert main([*argv, "--set", "trials.grasp_rule=nonsense"]) == 2
    assert "trials.grasp_rule" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (["report", "{tmp}/missing"], ("does not exist",)),
        (["report", "{tmp}"], ("not a run directory", "config.toml")),
        (["report", "{run}", "--replication", "7"], ("--replication 7", "allowed: 0, 1")),
        (["report", "{run}", "--trial", "2"], ("--trial 2", "allowed 0..1")),
        (["report", "{run}", "--replication", "-1"], ("--replication",)),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    run_dir: Path, tmp_path: Path, capsys, argv: list[str], needles: tuple[str, ...]
) -> None:
    argv = [a.format(tmp=tmp_path, run=run_dir) for a in argv]
    assert main(argv) == 2
    one_error_line(capsys, *needles)
    assert not (run_dir / "report.html").exists()


def test_evolve_writes_the_report_and_a_failing_report_loses_nothing(
    tmp_path: Path, capsys, monkeypatch: pytest.MonkeyPatch
) -> None:
    config = tmp_path / "tiny.toml"
    config.write_text(dumps(tiny_config(generations=2)))
    out = tmp_path / "run"
    argv = ["evolve", "--config", str(config), "--out", str(out), "--no-progress"]
    assert main([*argv, "--threads", "1"]) == 0
    assert f"wrote {out / 'report.html'}" in capsys.readouterr().out
    text = (out / "report.html").read_text("utf-8")
    assert f"evolve --config {config} --out {out} --no-progress --threads 1" in text

    import prehension_rs.report as report

    def broken(*args: object, **kwargs: object) -> str:
        raise ValueError("no disk\nleft")

    monkeypatch.setattr(report, "run_report", broken)
    again = tmp_path / "again"
    assert main(["evolve", "--config", str(config), "--out", str(again), "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert "prehension-rs: warning: no report written (no disk left)" in captured.err.splitlines()
    assert "done: best fitness" in captured.out
    assert (again / "rep_00" / "best_genomes.npy").is_file()
    assert not (again / "report.html").exists()
