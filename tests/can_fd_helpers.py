"""CAN FD and multiplexed test material shared by the decoder and the inspector tests: a DBC with
FD and multiplexed messages, random payloads of its messages and a log of them."""

from __future__ import annotations

import numpy as np

from brake_campaign.ingest.can.frames import CanFrames, payload_width

# Intel and Motorola signals anywhere in a 64-byte CAN FD payload (64-bit ones unaligned and
# reaching into a ninth byte, floats), a classic multiplexed message, a multiplexed FD message,
# a 10-byte FD message (sent in 12-byte frames) and extended (nested) multiplexing
FD_MUX_DBC = '''VERSION ""
BS_:
BU_: X
BO_ 300 Mux: 8 X
 SG_ Sel M : 0|8@1+ (1,0) [0|255] "" X
 SG_ A m0 : 8|16@1+ (0.1,0) [0|6553.5] "deg" X
 SG_ B m1 : 8|12@1- (1,0) [-2048|2047] "" X
 SG_ C m1 : 20|8@1+ (1,0) [0|255] "" X
 SG_ D m2 : 15|16@0+ (0.5,-100) [-100|32667.5] "bar" X
 SG_ Always : 56|8@1+ (1,0) [0|255] "" X
BO_ 2147484448 FDWide: 64 X
 SG_ Head : 0|64@1+ (1,0) [0|0] "" X
 SG_ Odd : 70|64@1+ (1,0) [0|0] "" X
 SG_ Mot : 143|24@0- (0.25,3) [0|0] "bar" X
 SG_ MotSpan : 164|62@0+ (1,0) [0|0] "" X
 SG_ F32 : 256|32@1- (1,0) [0|0] "" X
 SG_ F64 : 296|64@1- (1,0) [0|0] "" X
 SG_ Tail : 500|12@1+ (0.5,0) [0|2047.5] "km/h" X
BO_ 400 FDMux: 20 X
 SG_ Page M : 0|4@1+ (1,0) [0|15] "" X
 SG_ Count : 4|4@1+ (1,0) [0|15] "" X
 SG_ P0 m0 : 8|32@1+ (0.001,0) [0|4294967.295] "" X
 SG_ P1 m1 : 8|16@1- (1,0) [-32768|32767] "A" X
 SG_ P3 m3 : 100|50@1+ (1,0) [0|0] "" X
BO_ 401 FD10: 10 X
 SG_ X : 64|16@1+ (1,0) [0|65535] "" X
 SG_ Y : 7|8@0+ (1,0) [0|255] "" X
BO_ 500 Nested: 8 X
 SG_ Outer M : 0|4@1+ (1,0) [0|15] "" X
 SG_ Inner m1M : 4|4@1+ (1,0) [0|15] "" X
 SG_ InA m0 : 8|8@1+ (1,0) [0|255] "" X
 SG_ InB m1 : 8|16@1+ (1,0) [0|65535] "bar" X
 SG_ OuterTwo m2 : 8|16@1+ (1,0) [0|65535] "" X
BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG","reserved",\
"reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved",\
"reserved","StandardCAN_FD","ExtendedCAN_FD";
BA_DEF_DEF_ "VFrameFormat" "StandardCAN";
BA_ "VFrameFormat" BO_ 2147484448 15;
BA_ "VFrameFormat" BO_ 400 14;
BA_ "VFrameFormat" BO_ 401 14;
SIG_VALTYPE_ 2147484448 F32 : 1;
SIG_VALTYPE_ 2147484448 F64 : 2;
SG_MUL_VAL_ 500 InA Inner 0-0;
SG_MUL_VAL_ 500 InB Inner 1-1;
SG_MUL_VAL_ 500 Inner Outer 1-1;
SG_MUL_VAL_ 500 OuterTwo Outer 2-2;
'''.replace("\\\n", "")


def payloads(message, rng, n: int) -> np.ndarray:
    """Random payloads of one message, multiplexer values over the defined ones and beyond."""
    data = rng.integers(0, 256, (n, payload_width(message.length)), dtype=np.uint8)
    data[:, message.length:] = 0
    if message.name == "Mux":
        data[:, 0] = rng.integers(0, 4, n)  # 3 is no multiplexer value of the DBC
    elif message.name == "FDMux":
        data[:, 0] = (data[:, 0] & 0xF0) | rng.integers(0, 5, n)  # 2 and 4 are none
    elif message.name == "Nested":
        data[:, 0] &= 0x33  # Outer 0..3 (3: none), Inner 0..3 (2, 3: none where present)
    return data



def log_frames(db, rng, seconds: float = 2.0) -> CanFrames:
    """The five messages every 10 ms, in time order; FD messages as CAN FD frames (BRS set on
    FDWide), with payloads of random bits and multiplexer values, undefined ones included."""
    parts = []
    for k, message in enumerate(db.messages):
        n = int(seconds / 0.01)
        data = payloads(message, rng, n)
        fd = message.is_fd
        parts.append((0.01 * np.arange(n) + 0.0003 * k, message.frame_id, message.is_extended_frame,
                      message.length if not fd else {10: 12}.get(message.length, message.length),
                      data, fd, message.name == "FDWide"))
    t = np.concatenate([p[0] for p in parts])
    order = np.argsort(t, kind="stable")
    data = np.zeros((t.size, 64), np.uint8)
    row = 0
    for p in parts:
        data[row:row + p[4].shape[0], :p[4].shape[1]] = p[4]
        row += p[4].shape[0]

    def column(i, dtype):
        return np.concatenate([np.full(p[0].size, p[i], dtype) for p in parts])[order]

    return CanFrames(t[order], column(1, np.uint32), column(2, bool), column(3, np.uint8),
                     data[order], np.ones(t.size, np.int16), is_fd=column(5, bool),
                     bitrate_switch=column(6, bool))
