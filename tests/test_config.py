"""Presets, user files and --set overrides, merged and resolved by Rust."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from prehension_rs import Config, ConfigError
from prehension_rs._native import merge_layers
from prehension_rs._toml import dumps, loads
from prehension_rs.config import (
    PRESETS,
    EvolutionSettings,
    load_config,
    merge,
    preset_text,
)


def test_writer_round_trips_tricky_documents() -> None:
    doc = {
        "top": 1,
        "a": {"int": -3, "float": 1e-05, "big": 1.5e300, "neg_inf": -math.inf, "yes": True},
        "strings": {"q": 'say "hi"\\ \n\t', "uni": "Δθ 腕", "del": "\x7f", "empty": ""},
        "arrays": {
            "nums": [1, 2, 3],
            "nested": [[1.0, 2.0], [3.0]],
            "empty": [],
            "mixed": [1, "x"],
        },
        "deep": {"er": {"est": {"x": 1}}},
        "blocks": [
            {"from": "vision", "to": "arm"},
            {"from": "touch", "to": "hand", "sub": {"k": 2}},
        ],
        "quoted keys": {"a.b": 1, "": 2},
        "inline": {"list_of_tables_in_list": [[{"a": 1}]]},
        "empty_table": {},
    }
    assert loads(dumps(doc)) == doc


def test_writer_round_trips_the_complete_default_config() -> None:
    default = loads(Config().to_toml())
    assert loads(dumps(default)) == default
    assert loads(Config(default).to_toml()) == default


def test_writer_refuses_unknown_types() -> None:
    with pytest.raises(TypeError, match="set"):
        dumps({"a": {"b": {1, 2}}})


@pytest.mark.parametrize(
    ("item", "path", "value"),
    [
        ("evolution.generations=20", ["evolution", "generations"], 20),
        ("evolution.mutation_rate = 0.02", ["evolution", "mutation_rate"], 0.02),
        ("sensors.touch=false", ["sensors", "touch"], False),
        ('arm.actuator="pd"', ["arm", "actuator"], "pd"),
        ("arm.actuator=pd", ["arm", "actuator"], "pd"),
        ("scene.object_xy_m=[0.1, -0.2]", ["scene", "object_xy_m"], [0.1, -0.2]),
        ("a.b.c=x=y", ["a", "b", "c"], "x=y"),
        ("a.b=", ["a", "b"], ""),
    ],
)
def test_parse_override(item: str, path: list[str], value: object) -> None:
    want: object = value
    for part in reversed(path):
        want = {part: want}
    assert merge_layers([], [item]) == want


@pytest.mark.parametrize("item", ["no_equals", "=3", "a..b=1", ".a=1"])
def test_parse_override_rejects_malformed(item: str) -> None:
    with pytest.raises(ConfigError, match=r"section\.key=value"):
        merge_layers([], [item])


def test_overrides_and_merge_are_deep_and_do_not_mutate() -> None:
    base = {"evolution": {"population": 20, "parents": 4}, "x": {"y": {"z": 1}}}
    out = merge_layers([("base", base)], ["evolution.parents=5", "x.y.w=2", "new.key=true"])
    assert out == {
        "evolution": {"population": 20, "parents": 5},
        "x": {"y": {"w": 2, "z": 1}},
        "new": {"key": True},
    }
    assert base["evolution"]["parents"] == 4
    assert merge(base, {"x": {"y": {"z": 9}}, "evolution": 1}) == {
        "evolution": 1,
        "x": {"y": {"z": 9}},
    }
    with pytest.raises(ConfigError, match="not a section"):
        merge_layers([("base", base)], ["evolution.population.x=1"])
    # Layers of text and of data merge the same way, in order.
    text = "[evolution]\npopulation = 30\n[x.y]\nz = 2\n"
    assert merge_layers([("a", base), ("b", text)])["x"] == {"y": {"z": 2}}


def test_a_config_object_is_parsed_once_and_travels_as_it_is() -> None:
    import pickle

    config = load_config("quick", None, ["evolution.seed=6"])
    assert isinstance(config, Config)
    assert config.get("evolution.seed") == 6
    assert config.get("evolution")["seed"] == 6
    assert config.to_dict()["evolution"]["seed"] == 6
    assert Config(config) == config and Config(config.to_toml()) == config
    assert pickle.loads(pickle.dumps(config)) == config
    assert config.digest() == Config(config.to_dict()).digest() != Config().digest()
    assert len(config.digest()) == 64 and hash(config) == hash(Config(config.to_toml()))
    with pytest.raises(ConfigError, match=r"unknown config key 'evolution\.sed'.*seed"):
        config.get("evolution.sed")
    with pytest.raises(ConfigError, match="the sections: analysis, arm, body"):
        config.get("evolutions")
    with pytest.raises(ConfigError, match=r"a config key is a str .*, not an int"):
        config.get(3)  # type: ignore[arg-type]


def test_paper_preset_is_the_default_config() -> None:
    assert load_config("paper") == Config()
    evolution = EvolutionSettings.from_config(load_config("paper"))
    assert evolution == EvolutionSettings(100, 20, 5, 0.015, 400, 10, 1)


def test_quick_preset_is_small_and_runnable() -> None:
    quick = EvolutionSettings.from_config(load_config("quick"))
    assert quick.population == quick.parents * quick.copies_per_parent
    assert quick.population * quick.generations * quick.replications <= 1000
    assert quick.mutation_rate == pytest.approx(0.015, rel=0, abs=0)


def test_unknown_preset_names_the_allowed_values() -> None:
    with pytest.raises(ConfigError, match="unknown preset 'fast'; allowed: paper, quick"):
        load_config("fast")
    assert PRESETS == ("paper", "quick")
    assert "[evolution]" in preset_text("quick")


def test_layers_apply_in_order(tmp_path: Path) -> None:
    user = tmp_path / "user.toml"
    user.write_text("[evolution]\ngenerations = 30\nseed = 5\n")
    resolved = load_config("quick", user, ["evolution.seed=6"]).to_dict()
    assert resolved["evolution"]["generations"] == 30  # file over preset
    assert resolved["evolution"]["seed"] == 6  # --set over file
    assert resolved["evolution"]["population"] == 20  # preset kept
    # Defaults filled by Rust, exactly.
    assert resolved["evolution"]["mutation_rate"] == pytest.approx(0.015, rel=0, abs=0)


def test_config_may_be_text_or_dict() -> None:
    from_text = load_config("paper", "[evolution]\nseed = 3\n")
    from_dict = load_config("paper", {"evolution": {"seed": 3}})
    assert from_text == from_dict
    assert from_text.get("evolution.seed") == 3


def test_bad_configs_raise_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read config file"):
        load_config("paper", tmp_path / "missing.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("[evolution\n")
    with pytest.raises(ConfigError, match="invalid TOML"):
        load_config("paper", broken)
    with pytest.raises(ConfigError, match="bogus"):
        load_config("paper", None, ["evolution.bogus=1"])
    with pytest.raises(ConfigError, match="population"):
        load_config("paper", None, ["evolution.population=0"])


def test_population_must_match_parents_times_copies() -> None:
    with pytest.raises(ConfigError, match=r"population|parents"):
        EvolutionSettings.from_config(load_config("paper", None, ["evolution.population=90"]))
