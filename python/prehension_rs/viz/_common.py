"""Shared by the figures: the sensor layout and the link tree read from the core, saving
figures."""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Optional, Union

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from prehension_rs._files import atomic_write_figure, make_dir
from prehension_rs._native import Config, model_info

PathLike = Union[str, "os.PathLike[str]"]


def _sensor_group(name: str) -> slice:
    """Where sensor group ``name`` (``vision``, ``arm_proprio``, ``hand_proprio``,
    ``touch``) lies in the sensor vector, from the core's layout (``model_info``)."""
    for group in _sensor_layout():
        if group["name"] == name:
            return slice(int(group["offset"]), int(group["offset"]) + int(group["size"]))
    raise KeyError(name)


@functools.lru_cache(maxsize=1)
def _paper_model() -> Mapping[str, Any]:
    """``model_info`` of the paper's body, read once per process."""
    return model_info(Config())


def _sensor_layout() -> tuple[Mapping[str, Any], ...]:
    return tuple(_paper_model()["sensors"])


def _channels(name: str) -> tuple[str, ...]:
    return next(tuple(g["channels"]) for g in _sensor_layout() if g["name"] == name)


#: Touch sensor order (the core's layout): the five digits, then palm + wrist.
TOUCH_NAMES: tuple[str, ...] = _channels("touch")
#: Hand proprioceptor order (the core's layout): thumb MP-B, then the PIP of index to pinky.
FINGERS: tuple[str, ...] = _channels("hand_proprio")


def link_tree() -> tuple[Mapping[str, Any], ...]:
    """The paper's body's link tree (``model_info``'s ``links``: names, parents, touch
    sensors, ...), parents before children."""
    return tuple(_paper_model()["links"])


def _palm_name() -> Optional[str]:
    """The name of the paper's body's palm link (``model_info``'s ``scene.palm_link``)."""
    palm = _paper_model()["scene"]["palm_link"]
    return None if palm is None else str(palm)


def link_parents(
    names: Sequence[str], links: Optional[Sequence[Mapping[str, Any]]] = None
) -> list[Optional[int]]:
    """Each recorded link's parent (an index into ``names``; None: the torso), from the
    core's link tree (``model_info(...)["links"]``); a link the model does not have (a
    hand-made record) hangs on the link before it. ``links`` defaults to the paper's body.
    """
    if links is None:
        links = link_tree()
    index = {name: i for i, name in enumerate(names)}
    parent_of = {
        str(link["name"]): None if link["parent"] is None else str(links[link["parent"]]["name"])
        for link in links
    }
    out: list[Optional[int]] = []
    for i, name in enumerate(names):
        if name not in parent_of:
            out.append(i - 1 if i else None)
            continue
        parent = parent_of[name]
        out.append(None if parent is None else index.get(parent))
    return out


def _save(fig: Figure, out: Path, stem: str, formats: Sequence[str]) -> list[Path]:
    make_dir(out)
    written = []
    for ext in formats:
        path = out / f"{stem}.{ext}"
        atomic_write_figure(fig, path)
        written.append(path)
    plt.close(fig)
    return written


def _save_file(fig: Figure, out_file: PathLike) -> Path:
    path = Path(out_file)
    make_dir(path.parent)
    atomic_write_figure(fig, path)
    plt.close(fig)
    return path
