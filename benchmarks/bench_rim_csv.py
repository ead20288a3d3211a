"""Speed of the rim export reader, writer and alignment on a 20 s record at 2.5 kHz.

Each is timed against a reference doing the bare job in the same run, so the figures compare
across machines: the reader against ``pd.read_csv(decimal=",")`` of the data rows alone (no
checks), the writer against ``np.savetxt`` into a buffer with ``.`` replaced by ``,``.

    python benchmarks/bench_rim_csv.py
"""

from __future__ import annotations

import io
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd

from brake_campaign.align.sync import align_rim
from brake_campaign.core.channel_map import load_channel_map
from brake_campaign.ingest.rim_csv.reader import read_rim_csv
from brake_campaign.synthetic.writers.rim_csv import write_rim_from_canonical

N_SAMPLES = 50_000  # 20 s at 2.5 kHz
REPEAT = 15


def best_of(fn, repeat: int = REPEAT) -> float:
    """Median wall time of ``fn()`` [s]."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    cmap = load_channel_map("default")
    rng = np.random.default_rng(0)
    t_rim = np.arange(N_SAMPLES) / 2500.0
    drift_ppm, offset_s = 80.0, 0.4123
    t_ab_of_rim = offset_s + t_rim / (1 + drift_ppm * 1e-6)
    canonical = {m.canonical: rng.normal(0.0, 1000.0, N_SAMPLES)
                 for m in cmap.for_instrument("rim").values()}
    canonical["sync_rim_v"] = np.where((t_ab_of_rim % 1.0) < 0.010, 5.0, 0.2)
    start = datetime(2026, 6, 3, 9, 14, 2, 125000, tzinfo=UTC)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "rim.csv"

        def write() -> None:
            write_rim_from_canonical(path, t_rim, canonical, cmap, start_time_utc=start,
                                     sample_rate_hz=2500.0)

        def savetxt() -> None:
            buf = io.StringIO()
            table = np.column_stack([t_rim, *canonical.values()])
            np.savetxt(buf, table, fmt=["%.4f"] + ["%.1f"] * 7 + ["%.2f"], delimiter=";")
            buf.getvalue().replace(".", ",").encode()

        write()
        raw = path.read_bytes()
        body = raw.split(b"\n", 7)[7]

        def read() -> None:
            read_rim_csv(path, cmap)

        def bare_parse() -> None:
            pd.read_csv(io.BytesIO(body), sep=";", header=None, decimal=",", dtype=np.float64)

        rec = read_rim_csv(path, cmap)
        t_ab = np.arange(40_000) / 2000.0
        sync_ab = np.where((t_ab % 1.0) < 0.010, 5.0, 0.0)

        def align() -> None:
            align_rim(rec, t_ab, sync_ab, rim_start_offset_s=offset_s + 0.03)

        rows = [
            ("read_rim_csv", best_of(read), "pd.read_csv of the rows", best_of(bare_parse)),
            ("write_rim_from_canonical", best_of(write), "np.savetxt", best_of(savetxt, 5)),
            ("align_rim (8 channels)", best_of(align, 5), "", float("nan")),
        ]
    print(f"rim export: {N_SAMPLES} rows x 9 columns, {len(raw) / 1e6:.1f} MB")
    for name, t, ref_name, ref in rows:
        ref_text = f"  reference {ref_name}: {ref * 1e3:6.1f} ms" if ref_name else ""
        print(f"{name:26s} {t * 1e3:6.1f} ms{ref_text}")


if __name__ == "__main__":
    main()
