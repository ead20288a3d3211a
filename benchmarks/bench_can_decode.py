"""Speed of the CAN layer against its references, measured in the same run.

1. DBC decoding of the two campaign messages (ABS_WheelSpeeds, CDC_DamperCurrents): the
   vectorised :func:`brake_campaign.ingest.can.frames.decode` on 2 million frames against
   cantools' ``decode_message`` frame by frame on a subset.
2. The same for CAN FD and multiplexing: a 64-byte FD message with eight signals across its
   payload and a classic message with a multiplexer of four pages (one value undefined, its
   frames skipped), half of the frames each.
3. ASC parsing of a 20 s campaign log (4,000 frames): :func:`read_asc_frames` against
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
FD_MUX_DBC = """VERSION ""
BS_:
BU_: X
BO_ 800 Chassis: 64 X
 SG_ YawRate : 0|16@1- (0.01,0) [-327.68|327.67] "deg/s" X
 SG_ AccX : 16|16@1- (0.001,0) [-32.768|32.767] "m/s^2" X
 SG_ AccY : 103|16@0- (0.001,0) [-32.768|32.767] "m/s^2" X
 SG_ Steer : 160|16@1- (0.1,0) [-3276.8|3276.7] "deg" X
 SG_ Torque : 250|20@1+ (0.1,0) [0|104857.5] "N m" X
 SG_ Counter : 300|4@1+ (1,0) [0|15] "" X
 SG_ Wide : 330|60@1+ (1,0) [0|0] "" X
 SG_ Crc : 504|8@1+ (1,0) [0|255] "" X
BO_ 801 Paged: 8 X
 SG_ Page M : 0|2@1+ (1,0) [0|3] "" X
 SG_ P0 m0 : 8|16@1+ (0.1,0) [0|6553.5] "" X
 SG_ P1 m1 : 8|24@1- (1,0) [-8388608|8388607] "" X
 SG_ P2 m2 : 15|16@0+ (1,0) [0|65535] "" X
 SG_ Always : 56|8@1+ (1,0) [0|255] "" X
"""
FD_MUX_MAP = {"can": {
    "Chassis.YawRate": {"canonical": "p_wbc_fl_bar", "unit": "bar"},
    "Chassis.AccX": {"canonical": "a_x_body_mps2", "unit": "m/s^2"},
    "Chassis.AccY": {"canonical": "a_z_body_fl_mps2", "unit": "m/s^2"},
    "Chassis.Steer": {"canonical": "p_wbc_fr_bar", "unit": "bar"},
    "Chassis.Torque": {"canonical": "my_rim_fl_nm", "unit": "N m"},
    "Chassis.Counter": {"canonical": "damper_alive", "unit": "1"},
    "Paged.P0": {"canonical": "p_wbc_rl_bar", "unit": "bar"},
    "Paged.P1": {"canonical": "p_wbc_rr_bar", "unit": "bar"},
    "Paged.P2": {"canonical": "p_bmc_bar", "unit": "bar"},
    "Paged.Always": {"canonical": "damper_mode", "unit": "1"},
}}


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


def fd_mux_frames(db, n: int, seed: int = 0) -> CanFrames:
    """``n`` frames alternating between the FD message (64 bytes) and the multiplexed one."""
    rng = np.random.default_rng(seed)
    data = rng.integers(0, 256, (n, 64), dtype=np.uint8)
    paged = np.arange(n) % 2 == 1
    data[paged, 8:] = 0
    ids = np.where(paged, 801, 800).astype(np.uint32)
    return CanFrames(np.arange(n) * 0.0005, ids, np.zeros(n, bool),
                     np.where(paged, 8, 64).astype(np.uint8), data, np.ones(n, np.int16),
                     is_fd=~paged)


def bench_decode_fd_mux(n_frames: int, n_subset: int) -> None:
    from brake_campaign.core.channel_map import ChannelMap

    db = cantools.database.load_string(FD_MUX_DBC, database_format="dbc")
    cmap = ChannelMap.from_dict(FD_MUX_MAP, source="benchmark FD map")
    frames = fd_mux_frames(db, n_frames)
    decode(fd_mux_frames(db, 1000), db, cmap)  # warm up
    t_ours = best_of(lambda: decode(frames, db, cmap), 3)
    ids, data = frames.arbitration_id[:n_subset].tolist(), frames.data[:n_subset]
    payloads = [bytes(row[:64 if i == 800 else 8]) for i, row in zip(ids, data, strict=True)]

    def per_frame() -> None:
        for frame_id, payload in zip(ids, payloads, strict=True):
            try:
                db.decode_message(frame_id, payload, decode_choices=False)
            except cantools.database.errors.DecodeError:
                pass  # a page the DBC does not define: skipped, as decode() skips it

    t_ref = best_of(per_frame, 2)
    ours, ref = n_frames / t_ours, n_subset / t_ref
    print("DBC decode, CAN FD (64 bytes, 8 signals) and multiplexed (4 pages), half each:")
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
    bench_decode_fd_mux(args.frames, args.subset)
    bench_asc(db, cmap)


if __name__ == "__main__":
    main()
