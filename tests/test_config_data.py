"""The resolved config crosses as data: ``Config.to_dict`` is what its text parses to, every
default filled by Rust, and the Python package restates no default of the schema."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from conftest import TESTS_DIR, tiny_config
from prehension_rs import Config, ConfigError, load_config
from prehension_rs._toml import dumps, loads
from prehension_rs.config import resolved_dict

PACKAGE = TESTS_DIR.parent / "python" / "prehension_rs"


@pytest.mark.parametrize(
    "text",
    ["", load_config("paper"), load_config("quick"), dumps(tiny_config())],
    ids=["empty", "paper", "quick", "tiny"],
)
def test_the_dict_is_the_resolved_text_parsed(text: str) -> None:
    got = Config(text).to_dict()
    assert got == loads(Config(text).to_toml())
    assert got["trials"]["steps"] > got["trials"]["score_from_step"]


def test_resolved_dict_takes_every_config_source(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text(dumps(tiny_config()))
    want = Config(tiny_config()).to_dict()
    assert resolved_dict(tiny_config()) == want
    assert resolved_dict(path) == want
    assert resolved_dict(dumps(tiny_config())) == want
    assert resolved_dict(None) == Config().to_dict()
    with pytest.raises(ConfigError, match=r"trials\.steps"):
        resolved_dict({"trials": {"steps": -1}})


def test_a_date_is_refused_by_name_before_rust() -> None:
    import datetime

    with pytest.raises(TypeError, match=r"trials\.steps: cannot write a date as TOML"):
        dumps({"trials": {"steps": datetime.date(1979, 5, 27)}})


def test_no_python_module_restates_a_default_of_the_schema() -> None:
    # A ``.get("key", default)`` on a config section restates Rust's default.
    keys = ("steps", "score_from_step", "count", "objects", "position_grid", "position_x_m")
    pattern = re.compile(r"\.get\(\s*\"(" + "|".join(keys) + r")\"\s*,")
    found = [
        f"{path.relative_to(PACKAGE)}:{n}"
        for path in sorted(PACKAGE.rglob("*.py"))
        for n, line in enumerate(path.read_text("utf-8").splitlines(), 1)
        if pattern.search(line)
    ]
    assert not found, found
