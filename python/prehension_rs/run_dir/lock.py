"""A run directory's lock and its ownership guards: one process at a time, and a run writes
only inside directories of its own (never through a planted symlink)."""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path
from types import TracebackType
from typing import Optional

from prehension_rs._files import _file_kind, _link_target
from prehension_rs.errors import RunDirError

__all__ = ["DirectoryLock", "not_a_symlink", "own_subdir"]


def not_a_symlink(path: Path, remedy: str = "remove it or choose another directory") -> Path:
    """``path``; RunDirError if it is a symlink: a directory of a run's own (``rep_XX``) is
    never written through one, since a planted link would send its files anywhere (and
    replace the files of the same names there). ``remedy`` ends the message. (A command's
    default output directory, ``figs`` among them, is checked by ``_files.default_dir``.)"""
    if path.is_symlink():
        raise RunDirError(
            f"{os.fspath(path)!r} is a symlink (to {_link_target(path)!r}), not a directory "
            f"of this run; a run never writes through one: {remedy}"
        )
    return path


def own_subdir(path: Path) -> Path:
    """``path``, a directory a run creates inside its own (``rep_XX``), made if missing;
    RunDirError if it is a symlink (:func:`not_a_symlink`) or anything but a directory."""
    not_a_symlink(path)
    if path.exists() and not path.is_dir():
        raise RunDirError(f"{os.fspath(path)!r} is not a directory; remove it or choose another")
    path.mkdir(exist_ok=True)
    return path


class DirectoryLock:
    """An exclusive, non-blocking ``fcntl.flock`` on ``path`` for the life of a ``with``
    block: RunDirError if another process holds it. The kernel drops the lock when its
    holder dies, so a killed process never leaves it behind (the file itself stays). Not
    available where ``fcntl`` is not (Windows): there the lock is a no-op."""

    def __init__(self, path: Path, *, what: str) -> None:
        self.path = path
        self._what = what
        self._fd: Optional[int] = None

    def __enter__(self) -> DirectoryLock:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            return self
        fd = self._open()
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _read_holder(fd)
            os.close(fd)
            raise RunDirError(
                f"{os.fspath(self.path.parent)!r} is in use by another {self._what} "
                f"({holder} holds the lock {os.fspath(self.path)!r}); wait for it to end "
                "or choose another directory"
            ) from None
        except BaseException:
            os.close(fd)
            raise
        # For the message of a refused process only; the lock is the flock, not this text.
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return self

    def _open(self) -> int:
        """The lock file, opened without following a symlink and without blocking (a FIFO
        would block); RunDirError unless it is a regular file of one link, so that the PID
        written into it never lands in a file that a planted link points to."""
        where = os.fspath(self.path)
        flags = os.O_RDWR | os.O_CREAT | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0)
        try:
            fd = os.open(self.path, flags | getattr(os, "O_CLOEXEC", 0), 0o644)
        except OSError as exc:
            if exc.errno == errno.ELOOP or self.path.is_symlink():
                raise RunDirError(
                    f"the lock {where!r} is a symlink (to {_link_target(self.path)!r}), not "
                    "a lock file; a run never follows it: remove it or choose another directory"
                ) from None
            if exc.errno in (errno.EISDIR, errno.ENXIO, errno.ENODEV, errno.EACCES):
                raise RunDirError(
                    f"cannot open the lock {where!r}: {exc.strerror}; remove it or choose "
                    "another directory"
                ) from None
            raise
        try:
            info = os.fstat(fd)
        except BaseException:
            os.close(fd)
            raise
        if not stat.S_ISREG(info.st_mode):
            what = _file_kind(info.st_mode)
        elif info.st_nlink != 1:  # a hard link to a file elsewhere would be truncated
            what = f"a file with {info.st_nlink} hard links"
        else:
            return fd
        os.close(fd)
        raise RunDirError(
            f"the lock {where!r} is {what}, not a lock file; remove it or choose another directory"
        )

    def __exit__(
        self,
        kind: Optional[type[BaseException]],
        exc: Optional[BaseException],
        tb: Optional[TracebackType],
    ) -> None:
        if self._fd is not None:
            os.close(self._fd)  # releases the flock
            self._fd = None


def _read_holder(fd: int) -> str:
    try:
        pid = os.pread(fd, 32, 0).decode("ascii").strip()
    except (OSError, UnicodeDecodeError):
        pid = ""
    return f"process {pid}" if pid.isdigit() else "a process"
