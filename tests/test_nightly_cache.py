"""Cache keys, the file-hash memo, the exact outcome JSON and the failpoint spec."""

from __future__ import annotations

import datetime as dt
import math
import os
import signal

import numpy as np
import pandas as pd
import pytest

from brake_campaign.campaign.layout import discover_campaign
from brake_campaign.errors import WarehouseError
from brake_campaign.nightly import cache, codec, failpoints
from brake_campaign.nightly.state import read_file_memo, write_file_memo
from nightly_helpers import example_root


def test_the_outcome_json_gives_back_every_value_with_its_type():
    record = {
        "a_float": 1.0 / 3.0, "nan": math.nan, "inf": -math.inf, "int": 7, "none": None,
        "flag": True, "text": "r001 <b>", "f32": np.float32(0.1), "i32": np.int32(-5),
        "np_bool": np.bool_(False), "ts": pd.Timestamp("2026-06-03T09:00:00.123456789Z"),
        "dt": dt.datetime(2026, 6, 3, 9, 0, tzinfo=dt.UTC), "nat": pd.NaT,
    }
    back = codec.loads_record(codec.dumps_record(record))
    assert list(back) == list(record)
    for key, value in record.items():
        got = back[key]
        assert type(got) is type(value), key
        if isinstance(value, float) and math.isnan(value):
            assert math.isnan(got)
        elif value is not pd.NaT:
            assert got == value, key
    assert "NaN" not in codec.dumps_record(record)  # standard JSON throughout
    events = [{"run_id": "r001", "kind": "edge", "time_s": 2.5}, {"run_id": "r001"}]
    assert codec.loads_records(codec.dumps_records(events)) == events


def test_a_value_json_cannot_hold_is_an_error():
    with pytest.raises(WarehouseError, match="channel bad: cannot keep a list"):
        codec.dumps_record({"bad": [1, 2]})


def test_run_keys_change_with_each_input():
    base = dict(run_id="r001", files={"autobox_sha256": "a"}, sheet={"strategy": "hard"},
                problems=[], campaign="c", steps={"ingest": {"code": "1", "config": {}}})
    key = cache.run_key(**base)
    assert cache.run_key(**base) == key
    for change in ({"files": {"autobox_sha256": "b"}}, {"sheet": {"strategy": "soft"}},
                   {"problems": ["x"]}, {"campaign": "d"},
                   {"steps": {"ingest": {"code": "2", "config": {}}}},
                   {"steps": {"ingest": {"code": "1", "config": {"k": 1}}}}):
        assert cache.run_key(**{**base, **change}) != key, change


def test_code_versions_are_found_without_importing_and_absent_steps_say_so():
    assert len(cache.code_version("ingest")) == 64
    assert cache.code_version("ingest") != cache.code_version("tables")
    assert cache.module_available("brake_campaign.nightly.worker")
    assert not cache.module_available("brake_campaign.no_such_step")


def test_the_memo_hashes_a_file_again_only_when_size_or_mtime_change(tmp_path):
    root = example_root(tmp_path / "root", n_runs=1, seed=2) / "example_campaign"
    layout = discover_campaign(root)
    memo = read_file_memo(tmp_path / "wh", "example_campaign")
    first = cache.run_file_hashes(layout, "r001", memo)
    assert memo.changed and memo.hashed_bytes > 0
    write_file_memo(tmp_path / "wh", "example_campaign", memo)
    memo = read_file_memo(tmp_path / "wh", "example_campaign")
    assert cache.run_file_hashes(layout, "r001", memo) == first
    assert memo.hashed_bytes == 0 and not memo.changed  # nothing read again
    rim = root / "runs" / "r001" / "rim.csv"
    st = rim.stat()
    os.utime(rim, ns=(st.st_atime_ns, st.st_mtime_ns + 1))
    assert cache.run_file_hashes(layout, "r001", memo) == first  # same content
    assert memo.hashed_bytes == st.st_size and memo.changed
    rehash = read_file_memo(tmp_path / "wh", "example_campaign", rehash=True)
    cache.run_file_hashes(layout, "r001", rehash)
    assert rehash.hashed_bytes > st.st_size  # every file read


def test_the_campaign_inputs_cover_config_dbc_weather_and_transfer_function(tmp_path):
    root = example_root(tmp_path / "root", n_runs=1, seed=2) / "example_campaign"
    memo = cache.FileMemo()
    inputs = cache.campaign_inputs(discover_campaign(root), memo)
    assert set(inputs) == {"campaign.toml", "dbc", "transfer", "weather", "channel_map"}
    assert inputs["channel_map"] == "shipped default" and inputs["transfer"] == ""
    (root / "weather.csv").unlink()
    assert cache.campaign_inputs(discover_campaign(root), memo)["weather"] == ""


@pytest.mark.parametrize("spec, expected", [
    ("run-result:3", ("run-result", 3, "kill")), ("worker:r002", ("worker:r002", 1, "kill")),
    ("locked@hang", ("locked", 1, "hang")), ("index", ("index", 1, "kill")),
])
def test_failpoint_specs(monkeypatch, spec, expected):
    monkeypatch.setenv(failpoints.ENV, spec)
    assert failpoints._spec() == expected


def test_a_failpoint_fires_only_where_and_when_asked_for(monkeypatch):
    kills: list[tuple[int, int]] = []
    monkeypatch.setattr(failpoints.os, "kill", lambda pid, sig: kills.append((pid, sig)))
    monkeypatch.setattr(failpoints, "_counts", {})
    monkeypatch.setenv(failpoints.ENV, "index:2")
    failpoints.failpoint("run-result")  # another point
    failpoints.failpoint("index")  # the first pass of two
    assert kills == []
    failpoints.failpoint("index")  # the second
    assert kills == [(os.getpid(), signal.SIGKILL)]
    failpoints.failpoint("index")  # the third: it fires once
    monkeypatch.delenv(failpoints.ENV)
    failpoints.failpoint("index")  # unset: nothing
    assert kills == [(os.getpid(), signal.SIGKILL)]


def test_the_ingest_code_version_covers_every_module_the_ingest_path_loads():
    """A module of the ingest path missing from STEP_CODE would let a code change go unseen."""
    import subprocess
    import sys

    from brake_campaign.nightly.cache import STEP_CODE

    probe = ("import sys, brake_campaign.pipeline.ingest_run, brake_campaign.pipeline.campaign;"
             "print('\\n'.join(m for m in sys.modules if m.startswith('brake_campaign')))")
    loaded = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True,
                            text=True).stdout.split()
    covered = STEP_CODE["ingest"][0]
    packages = {"brake_campaign", "brake_campaign.pipeline", "brake_campaign.nightly",
                "brake_campaign.process",
                "brake_campaign.nightly.cache"}  # package inits and the cache itself
    missing = [m for m in loaded if m not in packages
               and not any(m == c or m.startswith(c + ".") for c in covered)]
    assert missing == []
