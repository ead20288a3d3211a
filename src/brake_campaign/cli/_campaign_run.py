"""Shared by ``ingest`` and ``process``: run a campaign with a progress bar and a summary."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from brake_campaign.core.gc_pause import collector_paused


def add_common_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("campaign_dir", type=Path, metavar="CAMPAIGN_DIR",
                        help="campaign folder (holding campaign.toml)")
    parser.add_argument("--warehouse", type=Path, required=True, metavar="DIR",
                        help="warehouse folder (created if absent)")
    parser.add_argument("--low-memory", action="store_true",
                        help="one run's data in memory at a time: store each run before the "
                             "next is read, in one thread (slower)")


def run_and_report(args: argparse.Namespace, *, process: bool) -> int:
    """Run the campaign; print every failed run with its reason. Exit 0 all ok, 1 some failed."""
    with collector_paused():  # brake_campaign.core.gc_pause: 0.23 s of CPU less
        # start-up: +707 ms CPU if at the top (bench_startup.py --lazy-imports)
        from brake_campaign.pipeline.campaign import (
            run_campaign,  # heavy: imported when the command runs
        )

    bar = tqdm(unit="run", disable=args.quiet or not sys.stderr.isatty(), file=sys.stderr)

    def progress(run_id: str, status: str, done: int, total: int) -> None:
        if args.quiet:
            return
        if bar.disable:  # not a terminal: plain log lines
            print(f"[{done}/{total}] {run_id}: {status}", file=sys.stderr)
            return
        bar.total = total
        bar.update(1)
        bar.set_postfix_str(f"{run_id} {status}")

    try:
        result = run_campaign(args.campaign_dir, args.warehouse, process=process,
                              progress=progress, low_memory=args.low_memory)
    finally:
        bar.close()
    for note in [] if args.quiet else result.notes:
        print(f"note: {note}")
    n_ok = len(result.outcomes) - len(result.failed)
    print(f"{result.campaign_id}: {n_ok} of {len(result.outcomes)} runs "
          f"{'processed' if process else 'ingested'} into {args.warehouse}")
    for outcome in result.failed:
        print(f"FAILED {outcome.run_id}: {outcome.error}")
    return 1 if result.failed else 0
