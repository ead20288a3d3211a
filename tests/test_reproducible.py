"""The same simulation seed gives byte-identical warehouse Parquet downstream.

Only the ingest log differs, by design: it records when each attempt ran and how long it took.
The two simulations go to different folders, so no absolute path may leak into the tables.
"""

import hashlib

from brake_campaign.pipeline.campaign import run_campaign
from brake_campaign.synthetic.physical.campaign import simulate_campaign


def _parquet_hashes(root):
    return {p.relative_to(root): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*.parquet"))
            if p.relative_to(root).parts[0] != "ingest_log"}


def test_same_seed_same_warehouse_bytes(tmp_path):
    hashes = []
    for name in ("first", "second"):
        truth = simulate_campaign(tmp_path / name / "campaigns", n_runs=4, seed=21,
                                  bad_run_share=0.25)
        run_campaign(truth.campaign_dir, tmp_path / name / "warehouse")
        hashes.append(_parquet_hashes(tmp_path / name / "warehouse"))
    assert len(hashes[0]) >= 1 + 2 * 3  # runs table, signals and derived of the good runs
    assert hashes[0] == hashes[1]
