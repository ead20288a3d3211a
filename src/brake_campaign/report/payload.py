"""What a compressed report page carries: plotly.js, the figures and the run series.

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

Each block's ``data-encoding`` says how its bytes became text: deflated, then base85 (the
default) or base64 (:mod:`brake_campaign.report.codec`).
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import cache, partial
from typing import Any

import numpy as np
import plotly.offline
from _plotly_utils.utils import convert_to_base64
from plotly.io.json import to_json_plotly

from brake_campaign.core.resources import resource_dir
from brake_campaign.report.codec import DEFAULT_ENCODING, encode
from brake_campaign.report.downsample import Packed16, unpack16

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
        """Number of values in the buffer."""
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


_json = partial(json.dumps, allow_nan=False, separators=(",", ":"))


def figure_json(fig: Any) -> dict[str, Any]:
    """A figure as the page carries it: ``{"data", "layout"}`` with every numeric array a
    typed-array spec (``{"dtype", "bdata"}``), as plotly's ``Figure.to_dict`` writes them.

    ``fig`` is plotly's JSON schema as plain dicts
    (:data:`brake_campaign.report.figures.Figure`, left as it is; a property set to None is
    left out, as plotly leaves it unset) or a plotly ``Figure``.
    """
    if not isinstance(fig, Mapping):
        return dict(fig.to_dict())
    d = _unset_none(dict(fig))  # new dicts: the caller's figure is left as it is
    convert_to_base64(d)
    return d


def _unset_none(obj: Any) -> Any:
    """``obj`` without the properties set to None, which plotly leaves unset."""
    if isinstance(obj, dict):
        return {k: _unset_none(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, list):
        return [_unset_none(v) if isinstance(v, dict) else v for v in obj]
    return obj


@dataclass(frozen=True)
class Payload:
    """The data blocks of a compressed page, as text.

    Attributes
    ----------
    plotly, data, series : str
        The blocks' text: deflated, then base85- or base64-encoded.
    data_bytes, series_bytes : int
        The size of the data and series blocks once inflated [bytes].
    series_values : int
        Codes in the series buffer.
    encoding : str
        ``deflate-raw+base85`` or ``deflate-raw+base64`` (the blocks' ``data-encoding``).
    bundle : str
        The plotly.js bundle carried: ``"cartesian"`` or ``"full"``.
    """

    plotly: str
    data: str
    series: str
    data_bytes: int
    series_bytes: int
    series_values: int
    encoding: str
    bundle: str


class PageData:
    """What the data blocks of one page will hold, collected figure by figure, run by run."""

    def __init__(self) -> None:
        self._figures: list[str] = []
        self._runs: list[str] = []
        self._series = SeriesBuffer()
        self.trace_types: set[str] = set()

    def add_figure(self, div_id: str, d: Mapping[str, Any], config: Mapping[str, Any]) -> None:
        """A top-level figure (as :func:`figure_json` writes it), drawn into the
        ``<div id=div_id>`` when the page loads."""
        self.trace_types.update(str(t.get("type", "scatter")) for t in d["data"])
        self._figures.append(f'{{"id":{_json(div_id)},"data":{to_json_plotly(d["data"])},'
                             f'"layout":{to_json_plotly(d["layout"])},"config":{_json(config)}}}')

    def add_run(self, spec: Mapping[str, Any]) -> int:
        """A run figure's spec, its series moved to the series buffer; its index.

        Raises
        ------
        ValueError
            The spec cannot be written as strict JSON (a NaN outside a packed series).
        """
        text = _json(self._series.embed(spec))
        self.trace_types.update(str(t.get("type", "scatter")) for t in spec["traces"])
        self._runs.append(text)
        return len(self._runs) - 1

    def payload(self, encoding: str = DEFAULT_ENCODING, *, full_plotly: bool = False) -> Payload:
        """The blocks as text, with the plotly.js bundle that draws every trace collected."""
        data = (f'{{"figures":[{",".join(self._figures)}],"runs":[{",".join(self._runs)}],'
                f'"streams":{_json(self._series.stream_starts)}}}').encode()
        series = self._series.to_bytes()
        bundle = "full" if full_plotly else plotly_bundle(self.trace_types)
        return Payload(plotly=plotly_js_payload(encoding, bundle), data=encode(data, encoding),
                       series=encode(series, encoding, block="series"), data_bytes=len(data),
                       series_bytes=len(series), series_values=self._series.n_values,
                       encoding=f"deflate-raw+{encoding}", bundle=bundle)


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
