"""Ctrl-C and progress bars of the run loop (``evolve``): a first Ctrl-C stops at the next
generation boundary, and bars show each replication's (or the whole run's) progress."""

from __future__ import annotations

import signal
import threading
from collections.abc import Sequence
from types import FrameType
from typing import TYPE_CHECKING, Any, Optional

import numpy as np

from prehension_rs._history import COLUMN, HISTORY_COLUMNS
from prehension_rs.config import EvolutionSettings

if TYPE_CHECKING:
    from prehension_rs.evolve import _Replication

__all__ = ["Progress", "StopOnSigint"]


class StopOnSigint:
    """Within the block, the first SIGINT asks to stop at the next generation boundary;
    a second one raises KeyboardInterrupt as usual."""

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None
        self._installed = False

    def __enter__(self) -> StopOnSigint:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)
            self._installed = True
        return self

    def _handle(self, signum: int, frame: Optional[FrameType]) -> None:
        self.requested = True
        signal.signal(signal.SIGINT, self._previous or signal.default_int_handler)

    def __exit__(self, *exc: object) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._previous or signal.default_int_handler)


class Progress:
    """Progress bars: one per replication or, with ``overall``, one for the whole run
    (readable while several replications advance together)."""

    def __init__(
        self, enabled: bool, settings: EvolutionSettings, *, overall: bool, n_trials: int
    ) -> None:
        self._enabled = enabled
        self._overall = overall
        self._n_trials = n_trials
        self._generations = settings.generations
        self._replications = settings.replications
        self._bars: dict[int, Any] = {}  # by replication
        self._run_bar: Any = None
        self._run_initial = 0  # generations done before the run bar is drawn

    def _new_bar(self, total: int, initial: int, desc: str) -> Any:
        from tqdm import tqdm

        return tqdm(
            total=total, initial=initial, desc=desc, unit="gen", dynamic_ncols=True, leave=True
        )

    def start(self, rep: _Replication) -> None:
        """``rep`` joins, with the generations it already has."""
        if not self._enabled:
            return
        done = len(rep.state.history)
        if not self._overall:
            self._bars[rep.index] = self._new_bar(self._generations, done, f"rep {rep.index:02d}")
        elif self._run_bar is None:
            self._run_initial += done
        elif done:  # a late joiner after a resume
            self._run_bar.update(done)

    def advance(self, reps: Sequence[_Replication]) -> None:
        """Each of ``reps`` has just finished one more generation."""
        if not self._enabled:
            return
        steps = []  # (evaluations, seconds) of each replication's last generation
        for rep in reps:
            history = rep.state.history
            before = history[-2] if len(history) > 1 else (0.0,) * len(HISTORY_COLUMNS)
            e, w = COLUMN["evaluations"], COLUMN["wall_s"]
            evaluations, seconds = history[-1][e] - before[e], max(history[-1][w] - before[w], 1e-9)
            steps.append((evaluations, seconds))
            if not self._overall:
                self._bars[rep.index].set_postfix(
                    {
                        "best": f"{history[-1][1]:.5f}",
                        "held": self.held(history[-1]),
                        "mean": f"{history[-1][2]:.5f}",
                        "evals/s": f"{evaluations / seconds:.1f}",
                    }
                )
                self._bars[rep.index].update(1)
        if self._overall:
            if self._run_bar is None:
                total = self._generations * self._replications
                self._run_bar = self._new_bar(total, self._run_initial, "replications")
            # The replications of a step share its time: evaluations add up, seconds do not.
            rate = sum(e for e, _ in steps) / max(s for _, s in steps)
            leader = max(reps, key=lambda rep: rep.state.history[-1][1]).state.history[-1]
            self._run_bar.set_postfix(
                {
                    "running": ",".join(f"{i:02d}" for i in sorted(r.index for r in reps)),
                    "best": f"{leader[1]:.5f}",
                    "held": self.held(leader),
                    "evals/s": f"{rate:.1f}",
                }
            )
            self._run_bar.update(len(reps))

    def held(self, row: Sequence[float]) -> str:
        """The held trials of a history row's best genome, as ``held 3/18`` shows them."""
        held = row[COLUMN["best_held_trials"]]
        return f"{int(held) if np.isfinite(held) else '?'}/{self._n_trials}"

    def finish(self, rep: _Replication) -> None:
        """``rep`` leaves (it is complete)."""
        bar = self._bars.pop(rep.index, None)
        if bar is not None:
            bar.close()

    def close(self) -> None:
        """Close every bar still open."""
        for bar in [*self._bars.values(), self._run_bar]:
            if bar is not None:
                bar.close()
        self._bars.clear()
        self._run_bar = None
