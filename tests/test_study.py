"""Issue 12, item 6: the stricter grasp rule (``trials.grasp_rule = "with_hand"``) and the
controlled runs of ``prehension-rs study``."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from conftest import TESTS_DIR, one_error_line
from prehension_rs import ConfigError, Evaluator, _native, load_config
from prehension_rs.cli import main
from prehension_rs.config import merge
from prehension_rs.study import COLUMNS, load_study

#: The best genome of generation 5 of the first campaign (results/paper_one, rep 0, in git at
#: commit eb4f3ed): under that campaign's single-multibody physics (FLICK_PHYSICS) it tips
#: the objects of trials 1 and 7 up against the hand for 11 and 17 grasp steps (no hold).
FLICK = TESTS_DIR / "data" / "flick_genome.npy"
FLICK_PHYSICS = (
    "physics.pgs_iterations=4",
    "physics.steps_per_control=4",
    "physics.friction_in_bias_pass=false",
)


def _rule(rule: str, slip: float = 0.1, *extra: str) -> str:
    return load_config(
        "paper", None, [f'trials.grasp_rule="{rule}"', f"trials.grasp_max_slip_m_s={slip}", *extra]
    )


def test_the_rule_only_scores_differently_and_with_hand_is_a_subset_of_contact() -> None:
    genome = np.load(FLICK)
    got = {
        rule: Evaluator(_rule(rule, 0.1, *FLICK_PHYSICS), 2).evaluate_trials(genome[None, :])
        for rule in ("contact", "with_hand")
    }
    c, w = got["contact"], got["with_hand"]
    # Same trajectories: the rule changes what is counted, never the physics.
    for key in ("reach", "min_distance_m", "final_height_m", "fell"):
        assert np.array_equal(c[key], w[key]), key
    assert np.all(w["grasp_steps"] <= c["grasp_steps"])
    assert np.all(w["longest_grasp_run"] <= c["longest_grasp_run"])
    # The flick's grasp steps are mostly gone: the object flies away from the hand.
    assert c["grasp_steps"].sum() >= 20
    assert w["grasp_steps"].sum() <= c["grasp_steps"].sum() // 2
    # A huge allowed slip is the paper's rule again, bit for bit.
    loose = Evaluator(_rule("with_hand", 1e9, *FLICK_PHYSICS), 2).evaluate_trials(genome[None, :])
    for key in ("fitness", "grasp_steps", "longest_grasp_run", "held", "total"):
        assert np.array_equal(loose[key], c[key]), key


def test_the_ceiling_holds_as_well_under_the_with_hand_rule() -> None:
    c = _native.run_ceiling(_rule("contact"))
    w = _native.run_ceiling(_rule("with_hand"))
    assert np.all(w["grasp_steps"] <= c["grasp_steps"])
    assert w["held"].sum() >= 17 and float(w["fitness"].sum()) >= 0.95
    assert np.array_equal(c["reach"], w["reach"])


def test_the_default_rule_is_the_papers_and_a_bad_slip_is_refused() -> None:
    text = _native.Config().to_toml()
    assert 'grasp_rule = "contact"' in text
    with pytest.raises(ConfigError, match=r"trials\.grasp_max_slip_m_s"):
        _rule("with_hand", 0.0)
    with pytest.raises(ConfigError, match=r"contact.*with_hand"):
        load_config("paper", None, ['trials.grasp_rule="firm"'])


_TINY = """
[study]
preset = "quick"
replications = 2
base.trials = { count = 1, steps = 60, score_from_step = 30 }
base.evolution = { generations = 2, population = 4, parents = 2, copies_per_parent = 2 }
measure = { trials = { grasp_rule = "contact" } }
[conditions.paper]
[conditions.with_hand]
trials = { grasp_rule = "with_hand" }
"""


def test_a_study_runs_every_condition_measures_them_and_resumes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = tmp_path / "s.toml"
    spec.write_text(_TINY, "utf-8")
    out = tmp_path / "out"
    assert main(["study", str(spec), "--out", str(out), "--no-progress", "--threads", "1"]) == 0
    printed = capsys.readouterr().out
    assert "| paper | 2 |" in printed and "| with_hand | 2 |" in printed
    with open(out / "study.csv", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == COLUMNS
    assert [(r["condition"], r["replication"]) for r in rows] == [
        ("paper", "0"),
        ("paper", "1"),
        ("with_hand", "0"),
        ("with_hand", "1"),
    ]
    assert (out / "study.png").is_file() and (out / "study.md").is_file()
    # Both conditions run from the same seeds: a replication's generator has drawn the same
    # numbers in both (breeding draws as many whichever parents are chosen), and the two
    # replications of a condition have different ones.
    states = {}
    for cond in ("paper", "with_hand"):
        for rep in (0, 1):
            with np.load(out / cond / f"rep_{rep:02d}" / "checkpoint.npz") as data:
                states[cond, rep] = (int(data["generation"]), str(data["rng_state"]))
    for rep in (0, 1):
        assert states["paper", rep] == states["with_hand", rep]
    assert states["paper", 0] != states["paper", 1]
    # The measured fitness is the best genome's F under the condition's config + measure.
    study = load_study(spec)
    cond = study.conditions[1]
    config = _native.Config(merge(cond.config, study.measure))
    genome = np.load(out / "with_hand" / "rep_01" / "best_genomes.npy")[-1]
    expected = Evaluator(config, 1).evaluate(genome[None, :])[0]
    assert float(rows[3]["measured_fitness"]) == pytest.approx(expected, rel=0, abs=1e-15)
    # Running again continues (here: nothing left to run) and gives the same table.
    before = (out / "study.csv").read_text()
    assert main(["study", str(spec), "--out", str(out), "--no-progress", "--threads", "1"]) == 0
    assert (out / "study.csv").read_text() == before


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[study]\nreplications = 0\n[conditions.a]\n", "study.replications"),
        ("[study]\npreset = 'huge'\n[conditions.a]\n", "study.preset"),
        ("[study]\nseeds = 3\n[conditions.a]\n", "study.seeds"),
        ("[study]\n", "conditions"),
        ("[conditions.a]\ntrials = { grasp_rule = 'firm' }\n", "conditions.a"),
        ("[conditions.a]\nevolution = { mutation_rate = 2.0 }\n", "evolution.mutation_rate"),
        ("[other]\n[conditions.a]\n", "unknown section"),
        ("[conditions.'a b']\n", "condition name"),
        ("not toml [", "invalid TOML"),
        # Genes evolved with 381 parameters cannot be measured under a network of 414.
        (
            "[study]\nmeasure = { network = { internal = 6 } }\n[conditions.a]\n",
            "study.measure changes the genome of conditions.a from 381 to",
        ),
    ],
)
def test_a_bad_study_file_gets_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, needle: str
) -> None:
    spec = tmp_path / "bad.toml"
    spec.write_text(text, "utf-8")
    out = tmp_path / "out"
    assert main(["study", str(spec), "--out", str(out)]) == 2
    one_error_line(capsys, needle)
    assert not out.exists()


def test_a_missing_study_file_gets_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["study", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")]) == 2
    one_error_line(capsys, "cannot be read")
