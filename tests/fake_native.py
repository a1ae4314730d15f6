"""A pure-Python stand-in for ``prehension_rs._native`` (development aid only).

With ``PREHENSION_FAKE_NATIVE=1`` the test suite installs this module in place of the
compiled one, so the GA, run loop and CLI can be exercised before (or without) a Rust
build. It follows ``_native.pyi`` with a cheap deterministic fitness; the real module is
always used otherwise.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np
import tomllib

__version__ = "0.0.0-fake"
HELD_MIN_RUN_STEPS = 100


class PrehensionError(Exception):
    pass


class ConfigError(PrehensionError):
    pass


class GenomeError(PrehensionError):
    pass


_DEFAULTS: dict[str, dict[str, Any]] = {
    "trials": {"steps": 400, "score_from_step": 200, "count": 18},
    "evolution": {
        "population": 100,
        "parents": 20,
        "copies_per_parent": 5,
        "mutation_rate": 0.015,
        "generations": 400,
        "replications": 10,
        "seed": 1,
    },
}
N_PARAMS = 381


def _dump(doc: dict[str, dict[str, Any]]) -> str:
    out = []
    for section, table in doc.items():
        out.append(f"[{section}]")
        for key, value in table.items():
            out.append(f"{key} = {str(value).lower() if isinstance(value, bool) else repr(value)}")
        out.append("")
    return "\n".join(out)


def default_config_toml() -> str:
    return _dump(_DEFAULTS)


def _resolve(text: str) -> dict[str, dict[str, Any]]:
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"invalid TOML: {exc}") from None
    out = {s: dict(t) for s, t in _DEFAULTS.items()}
    for section, table in doc.items():
        if section not in out or not isinstance(table, dict):
            raise ConfigError(f"unknown key `{section}`; allowed: {', '.join(out)}")
        for key, value in table.items():
            if key not in out[section]:
                raise ConfigError(f"unknown key `{section}.{key}`")
            expected = type(out[section][key])
            if expected is float and isinstance(value, int):
                value = float(value)
            if type(value) is not expected:
                raise ConfigError(f"{section}.{key}: expected {expected.__name__}, got {value!r}")
            out[section][key] = value
    for key in ("population", "parents", "copies_per_parent", "generations", "replications"):
        if out["evolution"][key] < 1:
            raise ConfigError(f"evolution.{key} = {out['evolution'][key]}: must be >= 1")
    if out["trials"]["count"] < 1 or out["trials"]["steps"] < 1:
        raise ConfigError("trials.count and trials.steps must be >= 1")
    return out


def resolve_config(toml_text: str) -> str:
    return _dump(_resolve(toml_text))


def model_info(toml_text: str) -> dict[str, Any]:
    cfg = _resolve(toml_text)
    return {
        "dofs": [
            {"name": f"dof{i}", "lo_deg": -90.0, "hi_deg": 0.0, "kind": "hand"} for i in range(27)
        ],
        "segments": [
            {"name": "upper_arm", "mass_kg": 0.3},
            {"name": "forearm", "mass_kg": 0.22047},
        ],
        "total_mass_kg": 0.52047,
        "n_sensors": 21,
        "n_motors": 16,
        "n_params": N_PARAMS,
        "n_trials": cfg["trials"]["count"],
    }


def hill_muscle_force(activation, length, velocity, t_max, config_toml=None):  # type: ignore[no-untyped-def]
    a, x, v, t = (np.asarray(z, dtype=np.float64) for z in (activation, length, velocity, t_max))
    k_sh, r_l, l_max, b = 3.0, 2.5, 3.7, 0.9
    a_sh = r_l**2 / (l_max - r_l) ** 2
    t_a = a * (t - a_sh * t * (x - r_l) ** 2 / r_l**2)
    t_p = t * (np.exp(k_sh * (x - r_l) / (l_max - r_l)) - 1) / (np.exp(k_sh) - 1)
    return np.asarray(t_a + t_p + b * v, dtype=np.float64)


class Evaluator:
    def __init__(self, config_toml: str, threads: int | None = None) -> None:
        self._cfg = _resolve(config_toml)
        self._threads = threads or os.cpu_count() or 1
        self._delay = float(os.environ.get("FAKE_EVAL_DELAY_S", "0"))
        self._target = np.linspace(-8.0, 8.0, N_PARAMS)

    n_params = property(lambda self: N_PARAMS)
    n_trials = property(lambda self: self._cfg["trials"]["count"])
    threads = property(lambda self: self._threads)

    def decode(self, genes):  # type: ignore[no-untyped-def]
        return np.asarray(genes, dtype=np.float64) / 65535.0 * 20.0 - 10.0

    def encode(self, params):  # type: ignore[no-untyped-def]
        return np.rint((np.asarray(params) + 10.0) / 20.0 * 65535.0).astype(np.uint16)

    def _check(self, genes):  # type: ignore[no-untyped-def]
        genes = np.asarray(genes)
        if genes.ndim != 2 or genes.shape[1] != N_PARAMS or genes.shape[0] == 0:
            raise GenomeError(f"expected (n >= 1, {N_PARAMS}), got {genes.shape}")
        if genes.dtype not in (np.uint16, np.float64):
            raise GenomeError(f"expected uint16 or float64, got {genes.dtype}")
        if genes.dtype == np.float64 and not np.isfinite(genes).all():
            raise GenomeError("parameters must be finite")
        return self.decode(genes) if genes.dtype == np.uint16 else genes

    def evaluate(self, genes):  # type: ignore[no-untyped-def]
        params = self._check(genes)
        if self._delay:
            time.sleep(self._delay * len(params))
        return 1.0 / (1.0 + np.abs(params - self._target).mean(axis=1))

    def evaluate_trials(self, genes):  # type: ignore[no-untyped-def]
        total = self.evaluate(genes)
        n = self.n_trials
        scored = self._cfg["trials"]["steps"] - self._cfg["trials"]["score_from_step"]
        grasp = np.floor(np.clip(total * 2 - 0.5, 0, 1)[:, None] * scored).astype(np.int64)
        grasp = np.repeat(grasp, n, axis=1)
        # One run of grasps at the end of each trial; closer the fitter.
        return {
            "fitness": np.repeat(total[:, None] / n, n, axis=1),
            "grasp_steps": grasp,
            "longest_grasp_run": grasp.copy(),
            "grasped_at_end": grasp > 0,
            "held": grasp >= HELD_MIN_RUN_STEPS,
            "min_distance_m": np.repeat(0.1 * (1.0 - total[:, None]), n, axis=1),
            "total": total,
        }

    def bench(self, genes, repeats=1):  # type: ignore[no-untyped-def]
        started = time.perf_counter()
        for _ in range(repeats):
            self.evaluate(genes)
        steps = len(genes) * self.n_trials * self._cfg["trials"]["steps"] * repeats
        return {"seconds": time.perf_counter() - started, "control_steps": steps}
