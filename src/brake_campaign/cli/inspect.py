"""``brake-campaign inspect FILE``: list the channels of an instrument file."""

from __future__ import annotations

import argparse
from pathlib import Path

from brake_campaign.ingest.formats import FORMATS
from brake_campaign.ingest.inspection import inspect_file

HELP = ("List the channels of an instrument file (MDF 4, rim CSV export, ASC, BLF): names, "
        "units, rasters, sample counts, channel groups and comments. The format is detected "
        "from the file's first bytes or its extension.")

EXIT_STATUS = {
    0: "the report was printed",
    2: "the file is missing, unreadable, of an unknown format or not what its format says",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="the file to inspect")
    inspectable = sorted(name for name, fmt in FORMATS.items() if fmt.inspector)
    parser.add_argument("--format", choices=inspectable, default=None,
                        help="read the file as this format instead of detecting it")


def run(args: argparse.Namespace) -> int:
    report = inspect_file(args.file, format=args.format)
    print(report.to_text())
    return 0
