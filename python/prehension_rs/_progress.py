"""Ctrl-C and progress of the run loop (``evolve``): a first Ctrl-C stops at the next
generation boundary, and bars show each replication's (or the whole run's) progress; without
bars, one log line per generation (logger ``prehension_rs.evolve``, which the CLI prints on
stderr) says the same, with an estimate of the time left."""

from __future__ import annotations

import logging
import signal
import sys
import threading
import time
from collections.abc import Sequence
from types import FrameType
from typing import Any, Optional, Protocol

import numpy as np

from prehension_rs.config import EvolutionSettings
from prehension_rs.run_dir.checkpoint import RepState
from prehension_rs.run_dir.history import COLUMN, HISTORY_COLUMNS

__all__ = ["LOG", "Progress", "StopOnSigint", "describe_budget", "duration"]


class _Replication(Protocol):
    """What the bars and log lines read of a replication in progress."""

    @property
    def index(self) -> int: ...

    @property
    def state(self) -> RepState: ...


#: The run loop's logger: the budget at the start, then (without bars) a line per generation.
LOG = logging.getLogger("prehension_rs.evolve")


def duration(seconds: float) -> str:
    """``seconds`` for a person: ``45 s``, ``12 min``, ``3 h 20 min``, ``2.6 days``."""
    if not np.isfinite(seconds):
        return "?"
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    if seconds < 2 * 86400:
        hours, minutes = divmod(round(seconds / 60), 60)
        return f"{hours} h {minutes:02d} min"
    return f"{seconds / 86400:.1f} days"


def describe_budget(settings: EvolutionSettings, n_trials: int, scored_steps: int) -> list[str]:
    """The banner of a run: its budget, and what its fitness F means on this protocol."""
    s = settings
    new_per_generation = s.population - s.parents
    evaluations = s.replications * (s.population + (s.generations - 1) * new_per_generation)
    return [
        f"budget: {s.replications} replication(s) x {s.generations} generations, population "
        f"{s.population} ({s.parents} parents x {s.copies_per_parent} copies), {n_trials} "
        f"trials per genome: at most {evaluations} evaluations",
        f"F (eq. 3): reaching alone (the hand at the object in every scored step, nothing "
        f"grasped) is worth at most 1/501 = {1 / 501:.4f}; each trial whose object is grasped "
        f"in all its {scored_steps} scored steps adds about 1/{n_trials} = {1 / n_trials:.3f}; "
        f"F = 1 is every trial held throughout",
    ]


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
        # Not through logging (it takes locks); stderr may be closed.
        try:
            sys.stderr.write(
                "\nCtrl-C: stopping after the current generation, with everything saved "
                "(Ctrl-C again to abort it)\n"
            )
            sys.stderr.flush()
        except (OSError, ValueError, AttributeError):
            pass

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
        # For the log lines' estimate of the time left: generations done in all, and those
        # done by this process in how long.
        self._done = 0
        self._done_here = 0
        self._started = time.monotonic()

    def _new_bar(self, total: int, initial: int, desc: str) -> Any:
        from tqdm import tqdm

        return tqdm(
            total=total, initial=initial, desc=desc, unit="gen", dynamic_ncols=True, leave=True
        )

    def start(self, rep: _Replication) -> None:
        """``rep`` joins, with the generations it already has."""
        done = len(rep.state.history)
        self._done += done
        if not self._enabled:
            if done:
                LOG.info("rep %02d resumes after generation %d", rep.index, done - 1)
            return
        if not self._overall:
            self._bars[rep.index] = self._new_bar(self._generations, done, f"rep {rep.index:02d}")
        elif self._run_bar is None:
            self._run_initial += done
        elif done:  # a late joiner after a resume
            self._run_bar.update(done)

    def advance(self, reps: Sequence[_Replication]) -> None:
        """Each of ``reps`` has just finished one more generation."""
        self._done += len(reps)
        self._done_here += len(reps)
        if not self._enabled:
            self._log(reps)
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

    def _log(self, reps: Sequence[_Replication]) -> None:
        left = self._generations * self._replications - self._done
        per_generation = (time.monotonic() - self._started) / max(self._done_here, 1)
        for rep in reps:
            history = rep.state.history
            row = history[-1]
            before = history[-2] if len(history) > 1 else (0.0,) * len(HISTORY_COLUMNS)
            e, w = COLUMN["evaluations"], COLUMN["wall_s"]
            evaluations, seconds = row[e] - before[e], max(row[w] - before[w], 1e-9)
            grasped = row[COLUMN["best_grasped_trials"]]
            LOG.info(
                "rep %02d gen %d (%d/%d): best F %.5f (grasped %s/%d, held %s), mean %.5f; "
                "%d evaluations in %.1f s (%.2f/s); the run has %d generation%s left, about %s",
                rep.index,
                int(row[0]),
                int(row[0]) + 1,
                self._generations,
                row[1],
                int(grasped) if np.isfinite(grasped) else "?",
                self._n_trials,
                self.held(row),
                row[2],
                int(evaluations),
                seconds,
                evaluations / seconds,
                left,
                "" if left == 1 else "s",
                duration(left * per_generation),
            )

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
