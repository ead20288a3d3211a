"""What a compressed report page carries: plotly.js and the data, deflated and base64-encoded.

plotly.js is 4.8 MB of text and the run series of a 200-run campaign several more; deflated
they shrink about threefold, and every browser the report targets (Chromium 103+, Firefox
113+, Safari 16.4+) inflates them itself with ``DecompressionStream("deflate-raw")``. The page
keeps them in ``<script type="application/octet-stream">`` data blocks, which the browser
neither runs nor shows; ``reports/static/report.js`` inflates plotly.js, runs it, then draws
the figures. Three blocks:

``payload-plotly``
    plotly.js, UTF-8.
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

The encoding is base64 (4/3 of the bytes): the browser decodes it natively, and a base85
alphabet safe inside ``<script>`` would save a further 6 % of the payload at the cost of a
decoder in JavaScript (``benchmarks/bench_report.py`` measures both).
"""

from __future__ import annotations

import base64
import zlib
from collections.abc import Mapping
from functools import cache
from typing import Any

import numpy as np
import plotly.offline

from brake_campaign.report.downsample import Packed16, unpack16

ENCODING = "deflate-raw+base64"
DEFLATE_LEVEL = 9


def deflate_raw(data: bytes, *, level: int = DEFLATE_LEVEL) -> bytes:
    """Raw deflate (RFC 1951, no zlib or gzip header), as ``DecompressionStream("deflate-raw")``
    inflates it."""
    packer = zlib.compressobj(level, zlib.DEFLATED, -15, 9)
    return packer.compress(data) + packer.flush()


def inflate_raw(data: bytes) -> bytes:
    """Inverse of :func:`deflate_raw`."""
    return zlib.decompress(data, -15)


def encode(data: bytes) -> str:
    """``data`` deflated and base64-encoded: the text of a payload block."""
    return base64.b64encode(deflate_raw(data)).decode("ascii")


def decode(text: str) -> bytes:
    """Inverse of :func:`encode` (what ``report.js`` does in the browser)."""
    return inflate_raw(base64.b64decode(text, validate=True))


@cache
def plotly_js_bytes() -> bytes:
    """plotly.js as shipped with plotly.py, UTF-8."""
    return plotly.offline.get_plotlyjs().encode("utf-8")


@cache
def plotly_js_payload() -> str:
    """plotly.js deflated and base64-encoded, made once per process (about 0.6 s)."""
    return encode(plotly_js_bytes())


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
