"""A property over the whole config schema (hypothesis): any value of any key is either
accepted, and then a trial runs and returns finite outcomes or says it diverged, or refused
with one ConfigError that names the key. Never a panic, another exception or a hang."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from prehension_rs import Config, ConfigError, Evaluator

#: The trial every accepted config runs: one short trial on one thread.
BASE: dict[str, dict[str, Any]] = {"trials": {"count": 1, "steps": 40, "score_from_step": 20}}

#: Keys whose value multiplies a trial's cost: a value accepted above these is checked by
#: building the Evaluator only (the trial would run for minutes, which is no defect).
COST_LIMITS = {
    ("trials", "steps"): 200,
    ("trials", "count"): 18,
    ("physics", "steps_per_control"): 8,
    ("physics", "pgs_iterations"): 64,
    ("network", "internal"): 50,
}


def _keys() -> list[tuple[str, str, Any]]:
    """(section, key, default) of every scalar or array key of the resolved defaults (the
    arrays of tables, network.blocks and analysis.test_objects, are left out)."""
    out = []
    for section, table in Config().to_dict().items():
        for key, value in table.items():
            if isinstance(value, list) and value and isinstance(value[0], dict):
                continue
            out.append((section, key, value))
    return out


KEYS = _keys()

_FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, -1.0, 1e-300, 1e300, -1e300, 5e-324]),
    st.floats(min_value=-10.0, max_value=10.0),
)
_INTS = st.one_of(
    st.integers(min_value=-(2**70), max_value=2**70),
    st.integers(min_value=-3, max_value=3000),
)
_WRONG = st.one_of(
    st.text(max_size=8),
    st.booleans(),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    st.lists(st.text(max_size=3), max_size=3),
)


def _near(default: Any) -> st.SearchStrategy[Any]:
    """Values a researcher would try: within a factor of 2 of the default, element-wise."""
    if isinstance(default, bool):
        return st.booleans()
    if isinstance(default, int):
        return st.integers(min_value=default // 2, max_value=2 * default + 1)
    if isinstance(default, float):
        lo, hi = sorted((default * 0.5, default * 2.0))
        return st.floats(min_value=lo, max_value=hi) if lo < hi else st.just(default)
    if isinstance(default, list):
        return st.tuples(*(_near(item) for item in default)).map(list)
    return st.just(default)


def _like(default: Any) -> st.SearchStrategy[Any]:
    """Values of the default's kind (near and far from it), or of another kind."""
    if isinstance(default, bool):
        same: st.SearchStrategy[Any] = st.booleans()
    elif isinstance(default, int):
        same = _INTS
    elif isinstance(default, float):
        same = st.one_of(_FLOATS, st.just(default * 10), st.just(-default))
    elif isinstance(default, str):
        same = st.one_of(st.text(max_size=12), st.just(default), st.just(default.upper()))
    elif isinstance(default, list):
        item = _like(default[0]) if default else _FLOATS
        n = len(default)
        same = st.one_of(
            st.lists(item, min_size=max(0, n - 1), max_size=n + 1),
            st.lists(item, min_size=n, max_size=n),
        )
    else:  # pragma: no cover - the schema has no other kind
        raise AssertionError(f"unexpected default {default!r}")
    return st.one_of(_near(default), _near(default), same, _WRONG)


@st.composite
def _one_key(draw: st.DrawFn) -> tuple[str, str, Any]:
    section, key, default = draw(st.sampled_from(KEYS))
    return section, key, draw(_like(default))


def _cheap(doc: dict[str, Any]) -> bool:
    resolved = Config(doc).to_dict()
    return all(
        not isinstance(resolved[s][k], int) or resolved[s][k] <= limit
        for (s, k), limit in COST_LIMITS.items()
    )


@settings(
    max_examples=300,
    deadline=None,
    derandomize=True,  # the same 300 examples on every run: CI is deterministic
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(_one_key())
def test_any_value_of_any_key_is_accepted_and_runs_or_refused_naming_the_key(
    case: tuple[str, str, Any],
) -> None:
    section, key, value = case
    doc = {s: dict(t) for s, t in BASE.items()}
    doc.setdefault(section, {})[key] = value
    try:
        evaluator = Evaluator(doc, threads=1)
    except ConfigError as exc:
        event("refused")
        message = str(exc)
        assert "\n" not in message.strip(), message
        assert f"{section}.{key}" in message or key in message, message
        return
    if not _cheap(doc):
        event("accepted, too costly to run")
        return
    genome = np.full(evaluator.n_params, 40000, np.uint16)
    outcome = evaluator.record(genome, 0)["outcome"]
    event("accepted, diverged" if outcome["diverged"] else "accepted, ran")
    if not outcome["diverged"]:
        for field in ("fitness", "reach", "final_height_m", "min_distance_m"):
            assert math.isfinite(outcome[field]), (field, outcome)
        assert 0.0 <= outcome["fitness"] <= 1.0


@pytest.mark.parametrize(("section", "key", "default"), KEYS, ids=lambda v: str(v)[:30])
def test_every_key_takes_its_own_default(section: str, key: str, default: Any) -> None:
    """The walk above covers every key: each one's default, given alone, is accepted as it is
    and comes back unchanged."""
    assert Config({section: {key: default}}).to_dict()[section][key] == default
