"""The model of ``model_info`` as text (``prehension-rs info``): every DOF with its range,
every segment's mass and the counts; and its JSON form's floats tidied."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

__all__ = ["format_model", "tidy_floats"]


def format_model(info: Mapping[str, Any], title: str) -> str:
    """The table of the model under the line ``title`` (no trailing newline)."""
    dofs = info.get("dofs", [])
    segments = info.get("segments", [])
    lines = [title, "", f"DOFs ({len(dofs)}):"]
    width = max((len(str(d.get("name", ""))) for d in dofs), default=4)
    lines.append(f"  {'name':<{width}}  {'kind':<10} {'lo_deg':>8} {'hi_deg':>8}")
    for d in dofs:
        lo, hi = float(d.get("lo_deg", "nan")), float(d.get("hi_deg", "nan"))
        lines.append(
            f"  {d.get('name', '?'):<{width}}  {d.get('kind', '')!s:<10} {lo:8.1f} {hi:8.1f}"
        )
    width = max((len(str(s.get("name", ""))) for s in segments), default=4)
    lines += ["", f"Segments ({len(segments)}):", f"  {'name':<{width}}  {'mass_g':>9}"]
    for s in segments:
        lines.append(
            f"  {s.get('name', '?'):<{width}}  {1000.0 * float(s.get('mass_kg', 0.0)):9.3f}"
        )
    lines += [
        "",
        f"total mass: {1000.0 * float(info.get('total_mass_kg', 0.0)):.2f} g",
        f"sensors: {info.get('n_sensors')}  motors: {info.get('n_motors')}  "
        f"parameters: {info.get('n_params')}  trials: {info.get('n_trials')}",
    ]
    return "\n".join(lines)


def tidy_floats(value: Any) -> Any:
    """``value`` with every float rounded to 12 significant digits (still a number), so
    that a degree converted from radians prints as 60.0, not 59.99999999999999."""
    if isinstance(value, float):
        return float(f"{value:.12g}") if math.isfinite(value) else value
    if isinstance(value, dict):
        return {k: tidy_floats(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [tidy_floats(v) for v in value]
    return value
