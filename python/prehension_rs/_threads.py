"""Keeps numpy's OpenBLAS to one thread; imported first by the package.

All heavy work runs in the Rust core; numpy's OpenBLAS worker threads would only spin beside
the evaluator's threads (measured: 3.8% of a 1-thread bench's CPU samples). A user's own
setting wins, and nothing changes if numpy was imported first.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
