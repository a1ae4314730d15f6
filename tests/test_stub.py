"""The stub ``_native.pyi`` against the compiled module, key by key: every dict a native
function returns has exactly the keys its TypedDict in the stub declares, with the dtypes
(stubtest checks the signatures, not what the dicts hold)."""

from __future__ import annotations

import ast
from importlib import resources
from typing import Any

import numpy as np
import pytest

from prehension_rs import _native
from prehension_rs._native import Config, Evaluator

#: The array aliases of the stub and the dtypes they stand for.
ALIASES = {"_F64": "float64", "_I64": "int64", "_Bool": "bool"}
CONFIG = Config({"trials": {"count": 2, "steps": 30, "score_from_step": 10}})


def _typed_dicts() -> dict[str, dict[str, tuple[str, bool]]]:
    """Each TypedDict of the stub: key -> (its annotation as written, whether required)."""
    text = resources.files("prehension_rs").joinpath("_native.pyi").read_text("utf-8")
    out: dict[str, dict[str, tuple[str, bool]]] = {}
    for node in ast.parse(text).body:
        bases = [ast.unparse(b) for b in getattr(node, "bases", [])]
        inherited = bases[:1] and bases[0] in out  # a TypedDict of the stub as its base
        if isinstance(node, ast.ClassDef) and ("TypedDict" in bases or inherited):
            fields = dict(out[bases[0]]) if inherited else {}
            for item in node.body:
                if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                    note = ast.unparse(item.annotation)
                    required = not note.startswith("NotRequired[")
                    if not required:
                        note = note.removeprefix("NotRequired[").removesuffix("]")
                    fields[item.target.id] = (note, required)
            out[node.name] = fields
    return out


STUB = _typed_dicts()


def _dtype(note: str) -> str | None:
    if note in ALIASES:
        return ALIASES[note]
    if note.startswith("npt.NDArray[np."):
        return note.removeprefix("npt.NDArray[np.").removesuffix("]")
    return None


def _check(name: str, got: dict[str, Any], *, optional_present: bool = False) -> None:
    fields = STUB[name]
    want = {k for k, (_, required) in fields.items() if required or optional_present}
    assert set(got) == want, f"{name}: the module returns {sorted(set(got) ^ want)} unlike the stub"
    for key, value in got.items():
        dtype = _dtype(fields[key][0])
        if dtype is not None:
            assert np.asarray(value).dtype == np.dtype(dtype), f"{name}.{key}"


@pytest.fixture(scope="module")
def genes() -> np.ndarray:
    ev = Evaluator(CONFIG, 1)
    return np.random.default_rng(3).integers(0, 1 << 16, (2, ev.n_params), dtype=np.uint16)


def test_the_outcome_dicts_are_the_stubs_and_the_cores_fields(genes: np.ndarray) -> None:
    ev = Evaluator(CONFIG, 1)
    _check("_TrialOutcomes", dict(ev.evaluate_trials(genes)))
    bounded = ev.evaluate_trials(genes, bounds=[0.5, float("-inf")])
    _check("_TrialOutcomes", dict(bounded), optional_present=True)
    for one in ev.evaluate_conditions([CONFIG], genes):
        _check("_TrialOutcomes", dict(one))
    _check("_OutcomeArrays", dict(_native.run_ceiling(CONFIG)))
    # The core's one list of fields: the stub's, in order, with its dtypes.
    fields = [(k, _dtype(note)) for k, (note, _) in STUB["_OutcomeArrays"].items()]
    assert fields == [tuple(f) for f in _native.OUTCOME_FIELDS]
    assert [k for k in STUB["_TrialOutcomes"] if k not in ("total", "stopped")] == [
        k for k, _ in fields
    ]


def test_a_record_is_the_stubs_trial_record(genes: np.ndarray) -> None:
    ev = Evaluator(CONFIG, 1)
    for record in (ev.record(genes[0], 1), _native.record_ceiling(CONFIG, 0)):
        _check("_TrialRecord", dict(record))
        assert list(record["outcome"]) == [k for k, _ in _native.OUTCOME_FIELDS]


def test_model_info_is_the_stubs_model_info() -> None:
    info = _native.model_info(CONFIG)
    _check("_ModelInfo", dict(info))
    nested = (
        ("links", "_LinkInfo"),
        ("sensors", "_SensorGroupInfo"),
        ("dofs", "_DofInfo"),
        ("segments", "_SegmentInfo"),
    )
    for key, name in nested:
        for item in info[key]:  # type: ignore[literal-required]
            _check(name, dict(item))
    _check("_SceneInfo", dict(info["scene"]))
    for obj in info["scene"]["trial_objects"]:
        _check("_TrialObjectInfo", dict(obj))
    # The sensor layout tiles the sensor vector, and names every value.
    offsets = [(g["offset"], g["size"], len(g["channels"])) for g in info["sensors"]]
    assert [o for o, _, _ in offsets] == list(np.cumsum([0] + [s for _, s, _ in offsets])[:-1])
    assert all(size == n for _, size, n in offsets)
    assert sum(size for _, size, _ in offsets) == info["n_sensors"]
