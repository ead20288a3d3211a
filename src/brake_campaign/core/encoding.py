"""What the bytes of a text file say about its encoding, for messages that tell how to fix it."""

from __future__ import annotations

#: bytes looked at to recognise UTF-16 text without a byte-order mark
_PROBE_BYTES = 256


def utf16_kind(raw: bytes) -> str:
    """How ``raw`` shows itself as UTF-16 text (``"byte-order mark FF FE"``, ``"little-endian,
    NUL bytes between the characters"``), or ``""`` when it does not look like UTF-16.

    Spreadsheet programs and some instrument software export "Unicode text" as UTF-16; the
    project's text formats are UTF-8, and a UTF-16 file would otherwise read as garbage.
    """
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        return f"byte-order mark {raw[0]:02X} {raw[1]:02X}"
    head = raw[:_PROBE_BYTES]
    even, odd = head[0::2], head[1::2]
    for nuls, other, order in ((odd, even, "little-endian"), (even, odd, "big-endian")):
        if len(nuls) >= 8 and nuls.count(0) >= 0.9 * len(nuls) and other.count(0) == 0:
            return f"{order}, NUL bytes between the characters"
    return ""
