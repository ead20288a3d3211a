"""Speed of the CAN layer against its references, measured in the same run.

1. DBC decoding of the two campaign messages (ABS_WheelSpeeds, CDC_DamperCurrents): the
   vectorised :func:`brake_campaign.ingest.can.frames.decode` on 2 million frames against
   cantools' ``decode_message`` frame by frame on a subset.
2. ASC parsing of a 20 s campaign log (4,000 frames): :func:`read_asc_frames` against
   python-can's ``ASCReader``.

Run: ``python benchmarks/bench_can_decode.py [--frames 2000000] [--subset 50000]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import can
import cantools
import numpy as np

from brake_campaign.core.channel_map import load_channel_map
from brake_campaign.core.resources import resource_dir
from brake_campaign.ingest.can.asc import read_asc_frames
from brake_campaign.ingest.can.frames import CanFrames, decode
from brake_campaign.synthetic.writers.can_asc import frames_from_canonical, write_asc

MESSAGES = ("ABS_WheelSpeeds", "CDC_DamperCurrents")


def spec_dbc() -> cantools.database.Database:
    shipped = resource_dir("data_schema") / "vehicle.dbc"
    fallback = Path(__file__).resolve().parents[1].parent / "shared" / "spec" / "vehicle.dbc"
    return cantools.database.load_file(shipped if shipped.is_file() else fallback)


def spec_frames(db, n: int, seed: int = 0) -> CanFrames:
    """``n`` frames alternating between the two spec messages, random payloads."""
    rng = np.random.default_rng(seed)
    ids = np.array([db.get_message_by_name(m).frame_id for m in MESSAGES], np.uint32)
    return CanFrames(np.arange(n) * 0.005, ids[np.arange(n) % 2], np.zeros(n, bool),
                     np.full(n, 8, np.uint8), rng.integers(0, 256, (n, 8), dtype=np.uint8),
                     np.ones(n, np.int16))


def best_of(func, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        func()
        times.append(time.perf_counter() - t0)
    return min(times)


def bench_decode(db, cmap, n_frames: int, n_subset: int) -> None:
    frames = spec_frames(db, n_frames)
    decode(spec_frames(db, 1000), db, cmap, required_messages=MESSAGES)  # warm up
    t_ours = best_of(lambda: decode(frames, db, cmap, required_messages=MESSAGES), 3)
    ids, data = frames.arbitration_id[:n_subset].tolist(), frames.data[:n_subset]
    payloads = [bytes(row) for row in data]

    def per_frame() -> None:
        for frame_id, payload in zip(ids, payloads, strict=True):
            db.decode_message(frame_id, payload, decode_choices=False)

    t_ref = best_of(per_frame, 2)
    ours, ref = n_frames / t_ours, n_subset / t_ref
    print(f"DBC decode, {', '.join(MESSAGES)}:")
    print(f"  vectorised decode():       {n_frames:>9,d} frames in {t_ours * 1e3:8.1f} ms "
          f"= {ours / 1e6:6.2f} M frames/s")
    print(f"  cantools decode_message(): {n_subset:>9,d} frames in {t_ref * 1e3:8.1f} ms "
          f"= {ref / 1e6:6.2f} M frames/s")
    print(f"  ratio: {ours / ref:.0f}x")


def bench_asc(db, cmap) -> None:
    t = np.arange(0.0, 20.0, 0.0005)
    canonical = {f"speed_wheel_{w}_mps": 27.8 - 1.3 * t for w in ("fl", "fr", "rl", "rr")}
    canonical |= {f"i_damper_{w}_a": np.full(t.size, 1.6) for w in ("fl", "fr", "rl", "rr")}
    canonical["damper_mode"] = np.ones(t.size)
    frames = frames_from_canonical(db, cmap, t, canonical)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "can.asc"
        t_write = best_of(lambda: write_asc(path, frames, start_time_utc=datetime.now(UTC)), 5)
        t_ours = best_of(lambda: read_asc_frames(path), 10)
        t_ref = best_of(lambda: list(can.ASCReader(str(path))), 5)

        def python_can_writer() -> None:
            with can.ASCWriter(str(Path(tmp) / "ref.asc")) as writer:
                for k in range(len(frames)):
                    writer.on_message_received(can.Message(
                        timestamp=float(frames.timestamps_s[k]),
                        arbitration_id=int(frames.arbitration_id[k]), is_extended_id=False,
                        dlc=8, data=bytes(frames.data[k]), channel=0))

        t_ref_write = best_of(python_can_writer, 3)
        size_kb = path.stat().st_size / 1024
    n = len(frames)
    print(f"ASC, 20 s campaign log ({n:,d} frames, {size_kb:.0f} KiB):")
    print(f"  read_asc_frames():  {t_ours * 1e3:7.2f} ms  ({n / t_ours / 1e6:5.2f} M frames/s)")
    print(f"  python-can reader:  {t_ref * 1e3:7.2f} ms  ({n / t_ref / 1e6:5.2f} M frames/s)"
          f"  ratio {t_ref / t_ours:.1f}x")
    print(f"  write_asc():        {t_write * 1e3:7.2f} ms")
    print(f"  python-can writer:  {t_ref_write * 1e3:7.2f} ms  ratio {t_ref_write / t_write:.1f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2_000_000)
    parser.add_argument("--subset", type=int, default=50_000)
    args = parser.parse_args()
    db, cmap = spec_dbc(), load_channel_map("default")
    bench_decode(db, cmap, args.frames, args.subset)
    bench_asc(db, cmap)


if __name__ == "__main__":
    main()
