"""Byte-level reading of the rim export (:mod:`brake_campaign.ingest.rim_csv.reader`).

The file's lines, the vectorised checks of the data block (field counts, a stray decimal
point) and the diagnosis of a field that is not a number, all on the bytes of the file read
once (no copies of the text), with the file, the run and the line in every message.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd

from brake_campaign.core.encoding import utf16_kind
from brake_campaign.errors import InputFileError, describe, excerpt

MAGIC = "Kistler RoaDyn export"
#: tokens the export writes for a missing sample
NAN_TOKENS = ("NaN", "nan", "NAN", "-nan", "-NaN")

_SEMICOLON, _NEWLINE, _CR, _TAB = ord(";"), ord("\n"), ord("\r"), ord("\t")


class _Context:
    """The file and run every message names."""

    def __init__(self, path: Path, run_id: str | None) -> None:
        self.path = path
        self.run_id = run_id
        self.warnings: list[str] = []

    def msg(self, problem: str, **kw: str | None) -> str:
        return describe(problem, file=self.path, run_id=self.run_id, **kw)

    def read_bytes(self) -> bytes:
        try:
            raw = self.path.read_bytes()
        except OSError as err:
            problem = f"cannot read rim export: {err.strerror or err}"
            raise InputFileError(self.msg(problem)) from err
        if not raw:
            raise InputFileError(self.msg("rim export is empty (0 bytes)",
                                          expected=f"a '# {MAGIC}' header", found="0 bytes"))
        utf16 = utf16_kind(raw)
        if utf16:
            raise InputFileError(self.msg(f"rim export is UTF-16 text ({utf16}); export it as "
                                          "UTF-8", expected=f"UTF-8 text starting '# {MAGIC}'",
                                          found=excerpt(raw)))
        return raw[3:] if raw.startswith(b"\xef\xbb\xbf") else raw


def _decode(line: bytes) -> str:
    try:
        return line.decode("utf-8")
    except UnicodeDecodeError:
        return line.decode("cp1252", errors="replace")


def _lines(raw: bytes) -> Iterator[tuple[int, str, int]]:
    """(line number, text without line end, offset of the next line) of ``raw``, lazily."""
    pos, line_no = 0, 0
    while pos < len(raw):
        end = raw.find(b"\n", pos)
        stop = len(raw) if end < 0 else end
        line_no += 1
        yield line_no, _decode(raw[pos:stop]).rstrip("\r"), stop + 1
        pos = stop + 1


def _first(raw: bytes) -> bytes:
    """The bytes of the first line (for a quote in a message: see :func:`excerpt`)."""
    return raw.split(b"\n", 1)[0][:80].rstrip(b"\r")


def _check_body(raw: bytes, start: int, n_fields: int, first_line: int, ctx: _Context
                ) -> tuple[np.ndarray, list[str]]:
    """Reject a stray decimal point and rows with the wrong field count (vectorised).

    The data block is ``raw[start:]`` (read in place, not copied). Returns the offset in it of
    each data row to parse: without trailing empty lines, and without a last row cut short by
    the end of the file (a warning).
    """
    dot = raw.find(b".", start)
    if dot >= 0:
        line_no = first_line + raw.count(b"\n", start, dot)
        text = _line_at(raw, dot)
        field = next((f for f in text.split(";") if "." in f), text)
        raise InputFileError(ctx.msg(
            f"line {line_no}: decimal point in a decimal-comma export (wrong export locale?)",
            expected=f"decimal commas like {excerpt(field.replace('.', ','))}",
            found=excerpt(field)))

    arr = np.frombuffer(raw, dtype=np.uint8, offset=start)
    binary = np.flatnonzero(((arr < 0x20) & (arr != _NEWLINE) & (arr != _CR) & (arr != _TAB))
                            | (arr > 0x7E))
    if binary.size:  # numbers, semicolons and NaN are ASCII: nothing else belongs here
        pos = start + int(binary[0])
        line_no = first_line + raw.count(b"\n", start, pos)
        begin = raw.rfind(b"\n", 0, pos) + 1
        end = raw.find(b"\n", pos)
        raise InputFileError(ctx.msg(
            f"line {line_no}: byte 0x{raw[pos]:02X} in a data row is not a number's text "
            "(a corrupt export, or not text at all)", expected="digits, ',', ';', '-' or NaN",
            found=excerpt(raw[begin:end if end >= 0 else len(raw)].rstrip(b"\r"))))
    ends = np.flatnonzero(arr == _NEWLINE)
    terminated = arr.size > 0 and arr[-1] == _NEWLINE
    if not terminated:
        ends = np.append(ends, arr.size)
    starts = np.concatenate(([0], ends[:-1] + 1))
    lengths = ends - starts
    has_cr = np.zeros(ends.size, dtype=bool)
    nonempty = lengths > 0
    has_cr[nonempty] = arr[ends[nonempty] - 1] == _CR
    empty = (lengths - has_cr) == 0
    n_lines = ends.size
    while n_lines and empty[n_lines - 1]:
        n_lines -= 1
    warnings: list[str] = []
    if n_lines == 0:
        raise InputFileError(ctx.msg(f"line {first_line}: no data rows after the units row"))
    counts = _semicolons_per_line(raw, start, arr, starts[:n_lines], ends[:n_lines])
    bad = np.flatnonzero((counts != n_fields - 1) | empty[:n_lines])
    last_is_cut = not terminated and n_lines == ends.size
    if bad.size and bad[-1] == n_lines - 1 and last_is_cut and counts[-1] < n_fields - 1:
        warnings.append(ctx.msg(
            f"line {first_line + n_lines - 1}: last row cut short by the end of the file "
            f"({counts[-1] + 1} of {n_fields} fields); dropped"))
        bad = bad[:-1]
        n_lines -= 1
    if bad.size:
        i = int(bad[0])
        text = _decode(raw[start + starts[i]:start + ends[i]]).rstrip("\r")
        found = "an empty line" if empty[i] else f"{counts[i] + 1} fields: {excerpt(text)}"
        raise InputFileError(ctx.msg(f"line {first_line + i}: broken row",
                                     expected=f"{n_fields} fields", found=found))
    if n_lines == 0:
        raise InputFileError(ctx.msg(f"line {first_line}: no complete data rows"))
    return starts[:n_lines], warnings


def _semicolons_per_line(raw: bytes, start: int, arr: np.ndarray, starts: np.ndarray,
                         ends: np.ndarray) -> np.ndarray:
    """Semicolons in each line ``arr[starts[i]:ends[i]]`` (``arr`` is ``raw[start:]``).

    Summed over [a line's start, the next line's start) in uint8, without a cast of the whole
    block (the last segment runs to the end of the block, whose further lines are empty);
    lines of more than 255 bytes, which could overflow uint8, are counted again exactly.
    """
    is_semicolon = (arr == _SEMICOLON).view(np.uint8)
    counts = np.add.reduceat(is_semicolon, starts, dtype=np.uint8).astype(np.int64)
    for i in np.flatnonzero(ends - starts > 255):
        counts[i] = raw.count(b";", start + int(starts[i]), start + int(ends[i]))
    return counts


def _line_at(body: bytes, pos: int) -> str:
    start = body.rfind(b"\n", 0, pos) + 1
    end = body.find(b"\n", pos)
    return _decode(body[start:end if end >= 0 else len(body)]).rstrip("\r")


def _read_options(names: list[str]) -> dict:
    # latin-1 decodes every byte: the numbers are ASCII, and a stray byte is then a field that
    # is not a number (named by its line) rather than a UnicodeDecodeError inside pandas
    return dict(sep=";", header=None, names=list(range(len(names))), engine="c",
                quoting=csv.QUOTE_NONE, skip_blank_lines=False, encoding="latin-1")


def _body_stream(raw: bytes, start: int) -> io.BytesIO:
    """A stream of ``raw`` positioned at the data block (it shares the bytes: no copy)."""
    stream = io.BytesIO(raw)
    stream.seek(start)
    return stream


def _diagnose_non_numeric(raw: bytes, start: int, n_rows: int, names: list[str],
                          first_line: int, ctx: _Context, err: ValueError) -> InputFileError:
    """Find the first field that is not a number (slow path, only when parsing failed)."""
    text = pd.read_csv(_body_stream(raw, start), dtype=str, na_filter=False, nrows=n_rows,
                       **_read_options(names))
    first: tuple[int, int, str] | None = None
    for c in text.columns:
        col = text[c].str.strip()
        numeric = pd.to_numeric(col.str.replace(",", ".", regex=False), errors="coerce")
        bad = np.flatnonzero(numeric.isna().to_numpy() & ~col.isin(NAN_TOKENS).to_numpy())
        if bad.size and (first is None or bad[0] < first[0]):
            first = (int(bad[0]), int(c), str(text[c].iloc[bad[0]]))
    if first is None:  # pragma: no cover - pandas refused something the diagnosis accepts
        return InputFileError(ctx.msg(f"data rows cannot be parsed as numbers: {err}"))
    row, col, value = first
    return InputFileError(ctx.msg(f"line {first_line + row}: broken row, column "
                                  f"{names[col]!r} is not a number",
                                  expected="a number with decimal comma or NaN",
                                  found=excerpt(value)))
