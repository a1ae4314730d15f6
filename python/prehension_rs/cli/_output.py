"""What the command writes besides a command's own results: the one-line error, the log
lines on stderr, and standard output guarded so that its failure is told apart from the
files a command reads and writes."""

from __future__ import annotations

import errno
import logging
import os
import sys
from typing import Any

__all__ = ["PROG", "GuardedStdout", "StderrHandler", "StdoutError", "fail"]

PROG = "prehension-rs"


def fail(message: str) -> int:
    """Prints ``message`` as one line ``prehension-rs: error: ...`` on stderr; returns 2."""
    line = " ".join(message.split())
    print(f"{PROG}: error: {line}", file=sys.stderr)
    return 2


class StdoutError(OSError):
    """Standard output cannot be written (a full disk, a closed pipe)."""


class GuardedStdout:
    """``sys.stdout`` during a command: a failed write or flush is a :class:`StdoutError`,
    told apart from the files a command reads and writes. After one, what is still buffered
    goes to the null device, so that Python's own flush at exit does not fail again."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner

    def write(self, text: str) -> int:
        if self.inner is None:  # started with standard output closed (`>&-`)
            raise StdoutError(errno.EBADF, "it is closed")
        try:
            return int(self.inner.write(text))
        except OSError as exc:
            raise self._failed(exc) from None

    def flush(self) -> None:
        if self.inner is None:
            return  # nothing was written
        try:
            self.inner.flush()
        except OSError as exc:
            raise self._failed(exc) from None

    def _failed(self, exc: OSError) -> StdoutError:
        real = sys.__stdout__
        if real is not None and self.inner is real:
            try:
                null = os.open(os.devnull, os.O_WRONLY)
                os.dup2(null, real.fileno())
                os.close(null)
            except (OSError, ValueError):
                pass
        return StdoutError(exc.errno, exc.strerror)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


class StderrHandler(logging.Handler):
    """The package's log lines on the ``sys.stderr`` of the moment, as ``prehension-rs: ...``."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.setFormatter(logging.Formatter(f"{PROG}: %(message)s"))

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stderr.write(self.format(record) + "\n")
            sys.stderr.flush()
        except (OSError, ValueError):
            pass
