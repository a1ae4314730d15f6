"""Figure 2 of the paper: Hill muscle force (eq. 1) against length for several activations,
at zero velocity (``prehension-rs figure muscle``)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from prehension_rs._files import atomic_write_figure
from prehension_rs._native import Config, hill_muscle_force

__all__ = ["image_formats", "plot_muscle"]


def image_formats() -> list[str]:
    """The image suffixes (without the dot) matplotlib can write here, sorted: ``pgf`` only
    where its TeX program (``pgf.texsystem``, xelatex by default) is installed."""
    import shutil

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    formats = dict(plt.figure().canvas.get_supported_filetypes())
    plt.close("all")
    if shutil.which(str(plt.rcParams["pgf.texsystem"])) is None:
        formats.pop("pgf", None)
    return sorted(formats)


def plot_muscle(out: Path, t_max: float, config: Optional[Config] = None) -> Path:
    """Draws the force of lengths 1.3..3.7 for activations 0 to 1 (``config``'s muscle, else
    the default one) into ``out``, whose suffix is the format; returns ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lengths = np.linspace(1.3, 3.7, 241)
    activations = (0.0, 0.25, 0.5, 0.75, 1.0)
    fig, ax = plt.subplots(figsize=(7.6, 4.4), dpi=150)
    for a in activations:
        force = hill_muscle_force(a, lengths, 0.0, t_max, config)
        ax.plot(lengths, force, label=f"{a:g}" + (" (passive)" if a == 0 else ""))
    ax.axvline(2.5, color="0.6", linestyle=":", linewidth=1)
    ax.annotate(
        r"rest length $R_L$",
        (2.5, 0),
        xytext=(4, 6),
        textcoords="offset points",
        fontsize=8,
        color="0.4",
    )
    ax.set_xlim(1.3, 3.7)
    ax.set_xlabel("muscle length x (1.3 = shortest, 3.7 = longest)")
    ax.set_ylabel(r"force $T = T_A + T_P$ (N)")
    ax.set_title(rf"Hill muscle force (eq. 1), $T_{{max}}$ = {t_max:g}, zero velocity")
    ax.grid(True, alpha=0.3)
    ax.legend(title="activation a", fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    atomic_write_figure(fig, out)
    plt.close(fig)
    return out
