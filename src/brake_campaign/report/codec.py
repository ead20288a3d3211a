"""How a report's data blocks become text: raw deflate, then base85 or base64.

The browser inflates raw deflate itself (``DecompressionStream("deflate-raw")``, Chromium 103+,
Firefox 113+, Safari 16.4+); the text encoding keeps the bytes inside a ``<script>`` data
block (:mod:`brake_campaign.report.payload`). Each block's ``data-encoding`` says how its
bytes became text:

``deflate-raw+base85`` (the default)
    5 characters per 4 bytes, big-endian, in the alphabet :data:`B85_ALPHABET`: printable
    ASCII but the double and single quote, ampersand, angle brackets, backslash and backtick,
    so no ``</script`` or ``<!--`` can form and nothing needs escaping. A last group of k < 4
    bytes is written as k + 1 characters (as Ascii85 does). 6 % smaller than base64;
    report.js decodes it in about 9 ms for plotly.js in Chromium, where the browser's native
    base64 takes about 1 ms (``benchmarks/bench_report.py``).
``deflate-raw+base64``
    4 characters per 3 bytes (RFC 4648), decoded natively by the browser.
"""

from __future__ import annotations

import base64
import zlib

import numpy as np

ENCODINGS: tuple[str, ...] = ("base85", "base64")
DEFAULT_ENCODING = "base85"
# deflate level and strategy per block, from bench_report.py's 200-run campaign: plotly.js is
# made once per process, so level 9 (full bundle: 1.469 MB, 0.35 s); the JSON deflates 5 % smaller
# filtered (0.138 MB); the series block at level 6 filtered is 1 % larger than at level 9
# (1.500 against 1.480 MB) in 0.17 s instead of 0.6 s
DEFLATE: dict[str, tuple[int, int]] = {"plotly": (9, zlib.Z_DEFAULT_STRATEGY),
                                       "data": (9, zlib.Z_FILTERED),
                                       "series": (6, zlib.Z_FILTERED)}
B85_ALPHABET = "".join(c for c in map(chr, range(0x21, 0x7F)) if c not in "\"&'<>\\`")[:85]
_B85 = np.frombuffer(B85_ALPHABET.encode("ascii"), dtype=np.uint8)
_B85_VALUE = np.full(256, 255, dtype=np.uint8)
_B85_VALUE[_B85] = np.arange(85, dtype=np.uint8)


def deflate_raw(data: bytes, *, level: int = 9,
                strategy: int = zlib.Z_DEFAULT_STRATEGY) -> bytes:
    """Raw deflate (RFC 1951, no zlib or gzip header), as ``DecompressionStream("deflate-raw")``
    inflates it."""
    packer = zlib.compressobj(level, zlib.DEFLATED, -15, 9, strategy)
    return packer.compress(data) + packer.flush()


def inflate_raw(data: bytes) -> bytes:
    """Inverse of :func:`deflate_raw`."""
    return zlib.decompress(data, -15)


def b85encode(data: bytes) -> str:
    """``data`` in the alphabet :data:`B85_ALPHABET`, 5 characters per 4 bytes."""
    pad = -len(data) % 4
    words = np.frombuffer(data + b"\0" * pad, dtype=">u4").astype(np.int64)
    digits = np.empty((words.size, 5), dtype=np.uint8)
    for k in range(4, -1, -1):
        words, digits[:, k] = np.divmod(words, 85)
    text = _B85[digits].tobytes()
    return text[:len(text) - pad].decode("ascii")


def b85decode(text: str) -> bytes:
    """Inverse of :func:`b85encode`.

    Raises
    ------
    ValueError
        A character outside the alphabet, a length that no byte string encodes to, or a group
        beyond 32 bits.
    """
    raw = text.encode("ascii", errors="replace")
    if len(raw) % 5 == 1:
        raise ValueError(f"base85 text of {len(raw)} characters: no byte string has that length")
    pad = -len(raw) % 5
    values = _B85_VALUE[np.frombuffer(raw + B85_ALPHABET[-1:].encode() * pad, dtype=np.uint8)]
    if (values == 255).any():
        at = int(np.argmax(values == 255))
        raise ValueError(f"character {text[at]!r} at {at} is not in the base85 alphabet")
    digits = values.reshape(-1, 5).astype(np.int64)
    words = np.zeros(digits.shape[0], dtype=np.int64)
    for k in range(5):
        words = words * 85 + digits[:, k]
    if (words >= 2**32).any():
        raise ValueError("a base85 group is beyond 32 bits")
    return words.astype(">u4").tobytes()[:len(raw) * 4 // 5]


def _check(encoding: str) -> None:
    if encoding not in ENCODINGS:
        raise ValueError(f"unknown payload encoding {encoding!r}; one of {list(ENCODINGS)}")


def encode(data: bytes, encoding: str = DEFAULT_ENCODING, *, block: str = "data") -> str:
    """``data`` deflated (as :data:`DEFLATE` says for ``block``) and written as text (base85
    or base64): a payload block."""
    _check(encoding)
    level, strategy = DEFLATE[block]
    packed = deflate_raw(data, level=level, strategy=strategy)
    return b85encode(packed) if encoding == "base85" else base64.b64encode(packed).decode()


def decode(text: str, encoding: str = DEFAULT_ENCODING) -> bytes:
    """Inverse of :func:`encode` (what ``report.js`` does in the browser)."""
    _check(encoding)
    packed = b85decode(text) if encoding == "base85" else base64.b64decode(text, validate=True)
    return inflate_raw(packed)


