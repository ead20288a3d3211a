"""Open an ASAM MDF 4 file read-only and check its block structure before asammdf parses it.

:func:`check_structure` walks every block reachable from the header, so an empty, truncated or
foreign file is an :class:`~brake_campaign.errors.InputFileError` naming the file before it is
parsed. :func:`open_mdf4` opens the file once, read-only, checks it through a read-only memory
map and hands asammdf that same handle, so nothing asammdf does can touch the original (a file
its recorder did not finalise is copied into memory first: asammdf finalises by writing).
"""

from __future__ import annotations

import io
import mmap
import os
import struct
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from os import PathLike

from asammdf import MDF
from asammdf.blocks.utils import MdfException

from brake_campaign.errors import InputFileError, describe

# first eight bytes of an MDF file; "UnFinMF " marks one whose recorder did not finalise it
MDF_MAGIC = (b"MDF     ", b"UnFinMF ")
# byte offset of id_unfin_flags in the identification block (non-zero: not finalised)
_ID_UNFINALISED_FLAGS = 60

# asammdf's failures on a file that passed the block check; wrapped with the file name
_ASAMMDF_ERRORS = (MdfException, struct.error, ValueError, zlib.error)


# ---------------------------------------------------------------- opening and checking


def read_bytes(path: str | PathLike[str], *, run_id: str | None = None) -> bytes:
    """The whole file, opened read-only; a missing or unreadable file is an InputFileError."""
    try:
        with open(path, "rb") as fh:
            return fh.read()
    except OSError as err:
        raise InputFileError(
            describe(f"cannot read file: {err.strerror or err}", file=path, run_id=run_id)
        ) from err


def check_structure(data: bytes | mmap.mmap, *, file: str | PathLike[str],
                    run_id: str | None = None) -> str:
    """Check that ``data`` is a complete MDF 4 file; return its version (``"4.10"``).

    Walks every block reachable from the header (each MDF 4 block starts with ``##`` and
    states its length and links), so a truncated file is reported before it is parsed.
    A file its recorder did not finalise (``UnFinMF``) is left to asammdf's finalisation.
    """
    if not data:
        raise InputFileError(describe("empty file (0 bytes)", file=file, run_id=run_id,
                                      expected="an MDF 4 file"))
    if data[:8] not in MDF_MAGIC:
        raise InputFileError(describe("not an MDF file", file=file, run_id=run_id,
                                      expected=f"first bytes {MDF_MAGIC[0]!r}",
                                      found=repr(data[:8])))
    version = data[8:16].decode("ascii", errors="replace").strip(" \0")
    if not version.startswith("4."):
        raise InputFileError(describe(f"MDF version {version} is not supported", file=file,
                                      run_id=run_id, expected="MDF 4.x"))
    if data[:8] == MDF_MAGIC[1]:
        return version
    size = len(data)
    seen: set[int] = set()
    todo = [0x40]  # the HD block follows the 64-byte identification block
    while todo:
        addr = todo.pop()
        if addr in seen:
            continue
        seen.add(addr)
        if addr + 24 > size:
            raise _truncated(file, run_id, addr, size)
        block_id = data[addr:addr + 4]
        length, n_links = struct.unpack_from("<QQ", data, addr + 8)
        if block_id[:2] != b"##" or length < 24 + 8 * n_links:
            raise InputFileError(describe(
                f"corrupt MDF file: no valid block at byte {addr}", file=file, run_id=run_id,
                found=repr(block_id)))
        if addr + length > size:
            raise _truncated(file, run_id, addr, size, block_id, length)
        links = struct.unpack_from(f"<{n_links}Q", data, addr + 24)
        todo.extend(link for link in links if link and link not in seen)
    return version


def _truncated(file, run_id, addr: int, size: int, block_id: bytes = b"",
               length: int = 24) -> InputFileError:
    what = f"block {block_id.decode('ascii', 'replace')} " if block_id else "a block "
    return InputFileError(describe(
        f"truncated MDF file: {what}at byte {addr} needs {length} bytes", file=file,
        run_id=run_id, expected=f"at least {addr + length} bytes", found=f"{size} bytes"))


@contextmanager
def open_mdf4(path: str | PathLike[str], *, run_id: str | None = None,
              notes: list[str] | None = None) -> Iterator[MDF]:
    """An asammdf ``MDF`` of ``path``, after :func:`check_structure`.

    The file is opened once, read-only. Its blocks are checked through a read-only memory
    map (only their headers are read); asammdf then reads the file through the same handle,
    which cannot write. A file its recorder left unfinalised (an interrupted recording) is
    copied into memory instead, because asammdf finalises it by writing to it, and a note
    saying so is appended to ``notes``.
    """
    try:
        handle = open(path, "rb")  # noqa: SIM115  closed on leaving the block below
    except OSError as err:
        raise InputFileError(
            describe(f"cannot read file: {err.strerror or err}", file=path, run_id=run_id)
        ) from err
    with handle:
        stream = _checked_stream(handle, path, run_id, notes)
        try:
            mdf = MDF(stream)
        except _ASAMMDF_ERRORS as err:
            stream.close()
            raise InputFileError(
                describe(f"MDF file cannot be parsed: {err}", file=path, run_id=run_id)
            ) from err
        try:
            yield mdf
        finally:
            mdf.close()
            # asammdf's MDF object holds reference cycles: closing the stream releases an
            # in-memory copy at once rather than when the cyclic garbage collector runs
            stream.close()


def _checked_stream(handle: io.BufferedReader, path: str | PathLike[str], run_id: str | None,
                    notes: list[str] | None) -> io.BufferedReader | io.BytesIO:
    """``handle`` itself once :func:`check_structure` passed, or an in-memory copy of an
    unfinalised file (which asammdf finalises by writing to it)."""
    try:
        size = os.fstat(handle.fileno()).st_size
        data: bytes | mmap.mmap = (mmap.mmap(handle.fileno(), 0, access=mmap.ACCESS_READ)
                                   if size else b"")
    except (OSError, ValueError) as err:
        raise InputFileError(
            describe(f"cannot read file: {getattr(err, 'strerror', None) or err}", file=path,
                     run_id=run_id)) from err
    try:
        check_structure(data, file=path, run_id=run_id)
        unfinalised = data[:8] == MDF_MAGIC[1]
        if unfinalised and notes is not None:
            notes.append(describe("file was not finalised by its recorder (interrupted "
                                  "recording?); read as asammdf finalises it", file=path,
                                  run_id=run_id))
        if unfinalised or struct.unpack_from("<H", data, _ID_UNFINALISED_FLAGS)[0]:
            return io.BytesIO(data[:])
    finally:
        if isinstance(data, mmap.mmap):
            data.close()
    return handle
