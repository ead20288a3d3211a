"""What a compressed report page carries: plotly.js and the data, deflated and base85-encoded.

plotly.js is 4.8 MB of text and the run series of a 200-run campaign several more; deflated
they shrink about threefold, and every browser the report targets (Chromium 103+, Firefox
113+, Safari 16.4+) inflates them itself with ``DecompressionStream("deflate-raw")``. The page
keeps them in ``<script type="application/octet-stream">`` data blocks, which the browser
neither runs nor shows; ``reports/static/report.js`` inflates plotly.js, runs it, then draws
the figures. Three blocks:

``payload-plotly``
    plotly.js, UTF-8: the cartesian partial bundle (``reports/static/vendor/``) when it draws
    every trace of the page, else plotly.py's full bundle (:func:`plotly_bundle`).
``payload-data``
    JSON ``{"figures": [{"id", "data", "layout", "config"}], "runs": [spec, ...],
    "streams": [start, ...]}``: the top-level figures and the per-run figure specs, whose
    packed series are references ``{"s", "at", "n", "offset", "scale"}`` into a stream of the
    series buffer.
``payload-series``
    The 16-bit codes of every packed series of the page end to end (:class:`SeriesBuffer`),
    stored as differences from the previous code (modulo 2**16), low bytes first, then high
    bytes: the differences of a signal are small, so the high-byte plane is mostly 0 and 255
    and deflates to little.

Each block's ``data-encoding`` says how its bytes became text:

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
import hashlib
import re
import zlib
from collections.abc import Iterable, Mapping
from functools import cache
from typing import Any

import numpy as np
import plotly.offline

from brake_campaign.core.resources import resource_dir
from brake_campaign.report.downsample import Packed16, unpack16

ENCODINGS: tuple[str, ...] = ("base85", "base64")
DEFAULT_ENCODING = "base85"
# deflate level and strategy per block, from bench_report.py's 200-run campaign: plotly.js is
# made once per process, so level 9 (1.469 MB, 0.35 s); the JSON deflates 5 % smaller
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


# plotly.js bundles a compressed page can carry: plotly.py's full one, or the cartesian
# partial bundle shipped in reports/static/vendor/ (npm plotly.js-cartesian-dist-min)
BUNDLES: tuple[str, ...] = ("cartesian", "full")
CARTESIAN_FILE = "vendor/plotly-cartesian.min.js"
CARTESIAN_SHA256 = "79542150855a52c567260e3137095dbe2b744e6d702a5cabe67da246942fba7a"
CARTESIAN_TRACES = frozenset({"bar", "box", "contour", "heatmap", "histogram", "histogram2d",
                              "histogram2dcontour", "image", "pie", "scatter", "scatterternary",
                              "violin"})
_VERSION = re.compile(r"plotly\.js (?:\([^)]*\) )?v(\d+\.\d+\.\d+)")


def plotly_js_version(source: bytes) -> str | None:
    """The version a plotly.js bundle states in its header comment, or None."""
    m = _VERSION.search(source[:300].decode("utf-8", errors="replace"))
    return m.group(1) if m else None


@cache
def plotly_js_bytes(bundle: str = "full") -> bytes:
    """A plotly.js bundle, UTF-8: ``"full"`` as plotly.py ships it, or ``"cartesian"``.

    Raises
    ------
    ValueError
        An unknown bundle, or a cartesian file that is not the one vendored (checksum).
    """
    if bundle == "full":
        return plotly.offline.get_plotlyjs().encode("utf-8")
    if bundle != "cartesian":
        raise ValueError(f"unknown plotly.js bundle {bundle!r}; one of {list(BUNDLES)}")
    path = resource_dir("reports") / "static" / CARTESIAN_FILE
    source = path.read_bytes()
    if hashlib.sha256(source).hexdigest() != CARTESIAN_SHA256:
        raise ValueError(f"{path}: not the vendored plotly.js cartesian bundle "
                         f"(SHA-256 differs from {CARTESIAN_SHA256})")
    return source


@cache
def cartesian_matches_plotly_py() -> bool:
    """Whether the vendored cartesian bundle is the plotly.js version plotly.py writes for."""
    try:
        cartesian = plotly_js_bytes("cartesian")
    except OSError:
        return False
    return plotly_js_version(cartesian) == plotly_js_version(plotly_js_bytes("full"))


def plotly_bundle(trace_types: Iterable[str]) -> str:
    """The smallest plotly.js bundle that draws every trace type of a page.

    ``"cartesian"`` when every type is in :data:`CARTESIAN_TRACES` and the vendored bundle is
    the version of plotly.py's plotly.js (figures are written by plotly.py for its own
    plotly.js); ``"full"`` otherwise. The cartesian bundle is 1.5 MB against 4.8 MB: a third
    of the page's size and of the time Chromium takes to run it.
    """
    if set(trace_types) <= CARTESIAN_TRACES and cartesian_matches_plotly_py():
        return "cartesian"
    return "full"


@cache
def plotly_js_payload(encoding: str = DEFAULT_ENCODING, bundle: str = "full") -> str:
    """A plotly.js bundle as a payload block, made once per process (0.1 s cartesian, 0.4 s
    full)."""
    return encode(plotly_js_bytes(bundle), encoding, block="plotly")


class SeriesBuffer:
    """The codes of every packed series of one page, in one buffer.

    Abscissae (a trace's ``x``: time) and ordinates (``y``) go to two streams stored one
    after the other: time axes are alike and deflate better among themselves (on a 30-run
    campaign, 4 % smaller than interleaved). A reference names its stream ``s`` and its start
    ``at`` within it; :attr:`stream_starts` places the streams in the buffer.
    """

    def __init__(self) -> None:
        self._streams: tuple[list[np.ndarray], list[np.ndarray]] = ([], [])
        self._sizes = [0, 0]

    @property
    def n_values(self) -> int:
        return sum(self._sizes)

    @property
    def stream_starts(self) -> list[int]:
        """Where each stream starts in the buffer [values]."""
        return [0, self._sizes[0]]

    def ref(self, packed: Packed16, *, stream: int = 1) -> dict[str, float | int]:
        """Append the codes of ``packed`` to ``stream`` (0 abscissae, 1 ordinates); the
        reference the page's JSON holds instead."""
        at = self._sizes[stream]
        self._streams[stream].append(np.asarray(packed.codes, dtype=np.uint16))
        self._sizes[stream] += packed.n
        return {"s": stream, "at": at, "n": packed.n, "offset": packed.offset,
                "scale": packed.scale}

    def embed(self, obj: Any, key: str | None = None) -> Any:
        """``obj`` (a run figure's spec) with every :class:`Packed16` in it replaced by its
        reference; a series under the key ``x`` goes to the abscissae."""
        if isinstance(obj, Packed16):
            return self.ref(obj, stream=0 if key == "x" else 1)
        if isinstance(obj, Mapping):
            return {k: self.embed(v, k) for k, v in obj.items()}
        if isinstance(obj, list | tuple):
            return [self.embed(v, key) for v in obj]
        return obj

    def codes(self) -> np.ndarray:
        """Every code, the streams one after the other (uint16)."""
        parts = [*self._streams[0], *self._streams[1]]
        return np.concatenate(parts) if parts else np.zeros(0, np.uint16)

    def to_bytes(self) -> bytes:
        """The buffer as stored: code differences, low-byte plane then high-byte plane."""
        diffs = np.diff(self.codes(), prepend=np.uint16(0)).astype("<u2")
        planes = diffs.view(np.uint8).reshape(-1, 2)
        return planes[:, 0].tobytes() + planes[:, 1].tobytes()


def series_from_bytes(raw: bytes) -> np.ndarray:
    """Inverse of :meth:`SeriesBuffer.to_bytes`: the codes, uint16 (``report.js`` does the same).

    Raises
    ------
    ValueError
        ``raw`` has an odd length.
    """
    if len(raw) % 2:
        raise ValueError(f"a series buffer has two bytes per value, got {len(raw)} bytes")
    planes = np.frombuffer(raw, dtype=np.uint8).reshape(2, -1)
    diffs = planes[0].astype(np.uint16) | (planes[1].astype(np.uint16) << 8)
    return np.cumsum(diffs, dtype=np.uint16)


def unpack_ref(codes: np.ndarray, ref: Mapping[str, float | int],
               stream_starts: list[int]) -> np.ndarray:
    """The values a reference of :meth:`SeriesBuffer.ref` stands for, from the decoded codes."""
    at, n = stream_starts[int(ref["s"])] + int(ref["at"]), int(ref["n"])
    return unpack16(Packed16(codes=codes[at:at + n], offset=float(ref["offset"]),
                             scale=float(ref["scale"])))
