"""Crash-safe file writes (a temp file in the same directory, fsync, then ``os.replace``),
and output paths checked before anything is written (a run directory's lock and guards are
in :mod:`prehension_rs.run_dir`)."""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import IO, Any, Union

from prehension_rs.errors import RunDirError, a_kind

__all__ = [
    "atomic_write",
    "atomic_write_figure",
    "atomic_write_staged",
    "atomic_write_text",
    "check_out_dir",
    "check_out_file",
    "check_out_path",
    "check_path",
    "default_dir",
    "make_dir",
    "naming",
    "remove_stale_temporaries",
]

#: The temporary files of :func:`atomic_write`: ``.NAME.tmpPID-HEX`` (``.NAME.tmpPID`` from
#: older versions).
_TEMPORARY = re.compile(r"^\..+\.tmp\d+(-[0-9a-f]+)?$")

#: Flags of a temporary file: created here, never through a symlink planted at its name.
_CREATE_NEW = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
_CREATE_NEW |= getattr(os, "O_CLOEXEC", 0)


def atomic_write(path: Path, write: Callable[[IO[bytes]], None]) -> None:
    """Write ``path`` through ``write(handle)`` so that readers see the old or the new file.

    An OSError without a file name (a full disk fails in ``write``, not in ``open``) is
    raised again with ``path`` as its file name, so that the message says which file.
    """
    tmp, fd = _create_temporary(path)
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(exc, OSError) and exc.filename is None:
            raise OSError(exc.errno, exc.strerror or str(exc), os.fspath(path)) from None
        raise
    _fsync_dir(path.parent)


def _create_temporary(path: Path) -> tuple[Path, int]:
    """A new file beside ``path`` with a name no other process can guess (a symlink planted
    at a predictable name would be followed), opened for writing. An OSError names ``path``,
    never the temporary file: its directory missing or not a directory, or ``path`` itself a
    directory."""
    if path.is_dir() and not path.is_symlink():
        raise IsADirectoryError(errno.EISDIR, "is a directory; give a file name", os.fspath(path))
    for _ in range(100):
        tmp = path.with_name(f".{path.name}.tmp{os.getpid()}-{secrets.token_hex(8)}")
        try:
            return tmp, os.open(tmp, _CREATE_NEW, 0o666)
        except FileExistsError:
            continue
        except (FileNotFoundError, NotADirectoryError) as exc:
            missing = isinstance(exc, FileNotFoundError)
            reason = "does not exist" if missing else "is not a directory"
            where = f"its directory {os.fspath(path.parent)!r} {reason}"
            raise type(exc)(exc.errno, where, os.fspath(path)) from None
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror or str(exc), os.fspath(path)) from None
    raise OSError(errno.EEXIST, "cannot create a temporary file", os.fspath(path))


@contextlib.contextmanager
def naming(path: Union[str, os.PathLike[str]]) -> Iterator[None]:
    """Within the block, an OSError without a file name (``write`` on a full disk) is raised
    again with ``path`` as its file name."""
    try:
        yield
    except OSError as exc:
        if exc.filename is not None:
            raise
        raise OSError(exc.errno, exc.strerror or str(exc), os.fspath(path)) from None


def atomic_write_text(path: Path, text: str) -> None:
    """:func:`atomic_write` for UTF-8 text."""
    data = text.encode("utf-8")

    def write(handle: IO[bytes]) -> None:
        handle.write(data)

    atomic_write(path, write)


def atomic_write_figure(figure: Any, path: Path) -> None:
    """:func:`atomic_write` for a matplotlib figure, in the format its suffix names (a full
    disk leaves the old file or none, never an empty image). The same figure gives the same
    bytes every time: an SVG or PDF carries no date and an SVG's element ids come from a
    fixed salt, so a redrawn figure that did not change leaves no change in git."""
    import matplotlib

    kind = path.suffix[1:].lower() or None
    metadata = {"svg": {"Date": None}, "pdf": {"CreationDate": None}}.get(kind or "")
    with matplotlib.rc_context({"svg.hashsalt": "prehension-rs"}):
        atomic_write(path, lambda handle: figure.savefig(handle, format=kind, metadata=metadata))


def atomic_write_staged(path: Path, write_file: Callable[[Path], None]) -> None:
    """:func:`atomic_write` for a writer that takes only a file name (matplotlib's animation
    writers): ``write_file`` writes a file of ``path``'s name in a new private temporary
    directory, whose bytes then replace ``path``. Nothing is written through a symlink
    planted at ``path``."""
    with tempfile.TemporaryDirectory(prefix="prehension-rs-") as tmp:
        staged = Path(tmp) / path.name
        with naming(path):  # a full disk names the output, not the staged file
            write_file(staged)
        with open(staged, "rb") as source:
            atomic_write(path, lambda handle: shutil.copyfileobj(source, handle))


def remove_stale_temporaries(directories: Iterable[Path]) -> list[Path]:
    """Remove the temporary files (``.NAME.tmpPID-HEX``) that a killed :func:`atomic_write`
    left in ``directories``, and anything else but a directory under such a name (a planted
    symlink is removed, never followed: unlinking a link leaves its target alone). Call it
    only while no other process writes there, e.g. under a :class:`DirectoryLock`; returns
    the entries removed. A directory that is a symlink is not looked into (it is not the
    run's own)."""
    removed = []
    for directory in directories:
        if directory.is_symlink() or not directory.is_dir():
            continue
        for entry in directory.iterdir():
            if not _TEMPORARY.match(entry.name):
                continue
            try:
                if stat.S_ISDIR(entry.lstat().st_mode):
                    continue
                entry.unlink()
            except FileNotFoundError:
                continue
            removed.append(entry)
    return removed


def check_path(value: object, what: str, error: type[Exception] = RunDirError) -> Path:
    """``value``, a path argument named ``what`` in errors, as a Path; ``error`` if it is
    not a str or os.PathLike of text, or is empty (``Path("")`` would be the current
    directory)."""
    if not isinstance(value, (str, os.PathLike)):
        raise error(f"{what} must be a path (a str or os.PathLike), got {a_kind(value)}")
    # An os.PathLike may still give bytes at run time, whatever its annotation says.
    raw: object = os.fspath(value)
    if not isinstance(raw, str):
        raise error(f"{what} must be a path as text, got {a_kind(raw)}")
    if not raw.strip():
        raise error(f"{what} must name a file or directory, got an empty string")
    return Path(raw)


def check_out_path(value: object, option: str) -> Path:
    """``value`` as a Path (:func:`check_path`); RunDirError also if it is a symlink whose
    target does not exist (``mkdir`` would say only "File exists")."""
    path = check_path(value, option)
    text = os.fspath(path)
    if path.is_symlink() and not path.exists():
        raise RunDirError(
            f"{option} {text!r} is a symlink to {os.readlink(path)!r}, which does not exist; "
            "create its target or choose another path"
        )
    return path


def check_out_file(value: object, option: str) -> Path:
    """``value``, a file a command is about to write, as a Path, checked before the work
    that fills it starts (:func:`check_out_path`, then RunDirError if it is a directory or
    its directory is missing or not a directory), so that a typo costs no run."""
    path = check_out_path(value, option)
    text = os.fspath(path)
    if path.is_dir() and not path.is_symlink():
        raise RunDirError(f"{option} {text!r} is a directory; give a file name")
    parent = path.parent
    if not parent.is_dir():
        reason = "is not a directory" if parent.exists() else "does not exist"
        raise RunDirError(f"{option} {text!r}: its directory {os.fspath(parent)!r} {reason}")
    return path


def check_out_dir(value: object, option: str = "--out") -> Path:
    """``value``, a directory a command is about to write into, as a Path, checked (not
    made) before the work that fills it: :func:`check_out_path`, then RunDirError if it
    exists as anything but a directory."""
    path = check_out_path(value, option)
    _dir_or_absent(path, f"{option} {os.fspath(path)!r}")
    return path


def make_dir(path: Path, option: str = "--out") -> Path:
    """``mkdir -p path`` after :func:`check_out_dir`; RunDirError if ``path`` (or a parent)
    is a file."""
    path = check_out_dir(path, option)
    path.mkdir(parents=True, exist_ok=True)
    return path


def default_dir(path: Path, remedy: str) -> Path:
    """``path``, the directory a command writes to when the user names none (``RUN_DIR/figs``,
    ``./demo``); RunDirError, ending in ``remedy``, if it is a symlink (a planted one would
    send the files anywhere and replace the files of the same names there) or exists as
    anything but a directory. The directory is not made here."""
    if path.is_symlink():
        raise RunDirError(
            f"{os.fspath(path)!r} is a symlink (to {_link_target(path)!r}); files are never "
            f"written through one to a directory the user did not name: {remedy}"
        )
    _dir_or_absent(path, repr(os.fspath(path)), f": {remedy}")
    return path


def _dir_or_absent(path: Path, label: str, remedy: str = "") -> None:
    if path.exists() and not path.is_dir():
        raise RunDirError(f"{label} exists and is not a directory{remedy}")


def _link_target(path: Path) -> str:
    try:
        return os.readlink(path)
    except OSError:
        return "?"


def _file_kind(mode: int) -> str:
    """What a non-regular file is, for a message: ``a FIFO``, ``a directory``..."""
    for test, name in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISLNK, "a symlink"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def _fsync_dir(directory: Path) -> None:
    # Makes the rename itself durable; not every platform can open a directory.
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
