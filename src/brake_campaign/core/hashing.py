"""Content hashes of raw files: what the runs table records and the nightly cache keys on."""

from __future__ import annotations

import hashlib
from pathlib import Path


def sha256_file(path: Path, chunk_bytes: int = 1 << 20) -> str:
    """Content hash of a file, read in chunks into one reused buffer (read-only)."""
    h = hashlib.sha256()
    buffer = memoryview(bytearray(chunk_bytes))
    with path.open("rb", buffering=0) as fh:
        while n := fh.readinto(buffer):
            h.update(buffer[:n])
    return h.hexdigest()
