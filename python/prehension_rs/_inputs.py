"""Bounded reads of input files: a file is opened without blocking, refused unless it is a
regular file no larger than a stated size, and an array's header is checked (dtype, shape,
and that its data is really there) before any of its data is read.

Every refusal is one line naming the file, of the exception type the caller gives (the
package's own: ConfigError, RunDirError, CheckpointError).
"""

from __future__ import annotations

import os
import stat
import tokenize
import zipfile
from collections.abc import Collection
from typing import IO, Any, Union

import numpy as np
import numpy.typing as npt

from prehension_rs._files import _file_kind

__all__ = [
    "MAX_ARRAY_BYTES",
    "MAX_TEXT_BYTES",
    "load_npy",
    "load_npz",
    "open_regular",
    "read_text",
]

#: The largest text file read (a config, a study file, a history): 64 MiB.
MAX_TEXT_BYTES = 64 << 20

#: The largest array file read (a genome file, ``best_genomes.npy``, a checkpoint): 2 GiB,
#: the bound on a population's genes.
MAX_ARRAY_BYTES = 2 << 30

PathLike = Union[str, "os.PathLike[str]"]


def open_regular(path: PathLike, *, what: str, error: type[Exception], limit: int) -> IO[bytes]:
    """``path`` opened for reading in binary; ``error`` unless it is a regular file of at
    most ``limit`` bytes. Never blocks (a FIFO is refused, not waited on); an OSError of
    ``open`` itself (no such file, no permission) is the caller's."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        info = os.fstat(fd)
        where = os.fspath(path)
        if not stat.S_ISREG(info.st_mode):
            raise error(f"{what} {where!r} is {_file_kind(info.st_mode)}, not a regular file")
        if info.st_size > limit:
            raise error(
                f"{what} {where!r} is {info.st_size} bytes, more than the {limit} bytes allowed"
            )
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_text(
    path: PathLike, *, what: str, error: type[Exception], limit: int = MAX_TEXT_BYTES
) -> str:
    """A UTF-8 text file, read as :func:`open_regular` allows (UnicodeDecodeError is the
    caller's); ``error`` also if it grows past ``limit`` while it is read."""
    with open_regular(path, what=what, error=error, limit=limit) as handle:
        data = handle.read(limit + 1)
    if len(data) > limit:
        raise error(f"{what} {os.fspath(path)!r} is more than the {limit} bytes allowed")
    return data.decode("utf-8")


#: What numpy's reading of a damaged ``.npy`` header or body can raise: its header is a
#: Python literal, parsed by ``ast`` and ``tokenize`` (SyntaxError, TokenError, and deeply
#: nested brackets a RecursionError).
_HEADER_ERRORS: tuple[type[BaseException], ...] = (
    ValueError,
    EOFError,
    KeyError,
    TypeError,
    SyntaxError,
    RecursionError,
    tokenize.TokenError,
)
#: What reading a ``.npy`` array may raise besides those: the file's own OSError.
_READ_ERRORS: tuple[type[BaseException], ...] = (*_HEADER_ERRORS, OSError)
#: What reading an ``.npz`` archive may raise besides those: the zip's own errors.
_ARCHIVE_ERRORS: tuple[type[BaseException], ...] = (
    *_HEADER_ERRORS,
    zipfile.BadZipFile,
    zipfile.LargeZipFile,
)


def _said(exc: BaseException) -> str:
    """An exception's message on one line."""
    return " ".join(str(exc).split()) or type(exc).__name__


def load_npy(
    path: PathLike, *, what: str, error: type[Exception], limit: int = MAX_ARRAY_BYTES
) -> npt.NDArray[Any]:
    """The array of a ``.npy`` file, its header checked before its data is read: ``error``
    if it is not a ``.npy`` file, holds objects, or claims more data than it holds."""
    where = os.fspath(path)
    with open_regular(path, what=what, error=error, limit=limit) as handle:
        size = os.fstat(handle.fileno()).st_size
        if handle.read(4) == b"PK\x03\x04":
            raise error(f"{what} {where!r} is an .npz archive, not a .npy array")
        handle.seek(0)
        try:
            _check_header(handle, size, where=f"{what} {where!r}", error=error)
            handle.seek(0)
            array: npt.NDArray[Any] = np.lib.format.read_array(handle, allow_pickle=False)
        except _READ_ERRORS as exc:
            if isinstance(exc, OSError) and exc.filename is not None:
                raise
            raise error(f"{what} {where!r} is not a .npy array: {_said(exc)}") from None
    return array


def load_npz(
    path: PathLike,
    keys: Collection[str],
    *,
    what: str,
    error: type[Exception],
    limit: int = MAX_ARRAY_BYTES,
) -> tuple[list[str], dict[str, npt.NDArray[Any]]]:
    """The names of an ``.npz`` archive's arrays, and those of them in ``keys``, each header
    checked before its data is read: ``error`` if it is not an ``.npz`` archive (a plain
    ``.npy`` file is not one), or a member is not a ``.npy`` array, holds objects, or
    claims more data than it holds or than ``limit``."""
    where = os.fspath(path)
    arrays: dict[str, npt.NDArray[Any]] = {}
    with open_regular(path, what=what, error=error, limit=limit) as handle:
        try:
            with zipfile.ZipFile(handle) as archive:
                members = {
                    info.filename[: -len(".npy")]: info
                    for info in archive.infolist()
                    if info.filename.endswith(".npy")
                }
                for key in keys:
                    info = members.get(key)
                    if info is None:
                        continue
                    shown = f"{what} {where!r}, array {key!r},"
                    if info.file_size > limit:
                        raise error(
                            f"{shown} is {info.file_size} bytes, more than the {limit} allowed"
                        )
                    with archive.open(info) as member:
                        _check_header(member, info.file_size, where=shown, error=error)
                    with archive.open(info) as member:
                        arrays[key] = np.lib.format.read_array(member, allow_pickle=False)
        except _ARCHIVE_ERRORS as exc:
            raise error(
                f"{what} {where!r} is corrupted or truncated (not an .npz archive of arrays): "
                f"{_said(exc)}"
            ) from None
        except OSError as exc:  # a zip member that does not decompress, say
            if exc.filename is not None:
                raise
            raise error(f"{what} {where!r} is corrupted or truncated: {exc}") from None
    return sorted(members), arrays


def _check_header(handle: IO[bytes], size: int, *, where: str, error: type[Exception]) -> None:
    """Read a ``.npy`` header from ``handle`` (``size`` bytes in all) and refuse an object
    dtype or a shape whose data would not fit in what follows the header."""
    version = np.lib.format.read_magic(handle)
    if version == (1, 0):
        shape, _, dtype = np.lib.format.read_array_header_1_0(handle)
    elif version == (2, 0):
        shape, _, dtype = np.lib.format.read_array_header_2_0(handle)
    else:
        raise error(f"{where} has .npy format version {version}, not 1.0 or 2.0")
    if dtype.hasobject:
        raise error(f"{where} holds Python objects ({dtype}), not numbers")
    count = 1
    for n in shape:
        count *= int(n)
    needed = count * dtype.itemsize
    available = size - handle.tell()
    if needed > available:
        raise error(
            f"{where} claims shape {tuple(shape)} of {dtype} ({needed} bytes) but holds "
            f"{max(available, 0)} bytes of data"
        )
