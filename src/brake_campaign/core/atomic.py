"""Atomic file writes: a temporary file beside the target, flushed to disk, renamed over it.

A reader, or a process killed half-way, sees either the old file or the new one, never a
partial one. Every writer of the project goes through :func:`atomic_path`. A write that the
system refuses (a full disk, a read-only folder, a quota) raises
:class:`~brake_campaign.errors.WarehouseWriteError` naming the file and the system's reason, and
leaves nothing behind: the target keeps its old content, the temporary file is removed.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from os import PathLike
from pathlib import Path

from brake_campaign.errors import WarehouseWriteError, describe, os_error_text

#: Mode of written files: ordinary shared files (a bare ``mkstemp`` would leave 0600).
FILE_MODE = 0o644


@contextmanager
def atomic_path(path: str | PathLike[str], *, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a fresh temporary path beside ``path`` to write to; on leaving the block without
    an exception, flush it to disk and rename it over ``path``; otherwise remove it.

    ``suffix`` ends the temporary name (a library that insists on an extension, as asammdf
    does on ``.mf4``, gets its way).
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise write_error(path.parent, err, what="cannot create the folder") from err
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:12]}{suffix}")
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass  # a folder that refuses the write may refuse the removal: nothing was made
        if isinstance(exc, OSError):
            raise write_error(path, exc) from exc
        raise


def write_error(path: str | PathLike[str], err: OSError, *, what: str = "cannot write"
                ) -> WarehouseWriteError:
    """The error of a write the system refused: the path and the reason (errno name and
    text, e.g. ``"No space left on device (ENOSPC)"``)."""
    return WarehouseWriteError(describe(f"{what}: {os_error_text(err)}", file=path))


def remove_file(path: str | PathLike[str]) -> None:
    """Remove ``path`` if it exists; a removal the system refuses raises
    :class:`~brake_campaign.errors.WarehouseWriteError` naming it."""
    try:
        Path(path).unlink(missing_ok=True)
    except OSError as err:
        raise write_error(path, err, what="cannot remove") from err


def atomic_write_bytes(path: str | PathLike[str], data: bytes | Iterable[bytes]) -> Path:
    """Write ``data`` (bytes, or chunks of bytes) to ``path`` atomically."""
    path = Path(path)
    with atomic_path(path) as tmp, tmp.open("wb") as fh:
        if isinstance(data, bytes | bytearray | memoryview):
            fh.write(data)
        else:
            for chunk in data:
                fh.write(chunk)
    return path


def atomic_write_text(path: str | PathLike[str], text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically (newlines written as given)."""
    return atomic_write_bytes(path, text.encode("utf-8"))
