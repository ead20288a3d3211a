"""The reference revision of a benchmark: its code, run with this checkout's interpreter."""

from __future__ import annotations

import subprocess
import tarfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def extract_baseline(rev: str, where: Path) -> Path | None:
    """``src`` and the shipped data of ``rev``, extracted with ``git archive`` below ``where``;
    the path of its ``src`` (to put first on ``PYTHONPATH``), None for ``rev == "none"``."""
    if rev == "none":
        return None
    archive = where / "baseline.tar"
    with archive.open("wb") as f:
        subprocess.run(["git", "-C", str(REPO), "archive", rev, "src", "data_schema",
                        "pipelines", "reports"], check=True, stdout=f)
    with tarfile.open(archive) as tar:
        tar.extractall(where / "baseline", filter="data")
    return where / "baseline" / "src"
