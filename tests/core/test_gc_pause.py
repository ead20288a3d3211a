"""The collector is paused inside the block, frozen and restored after it."""

from __future__ import annotations

import gc

import pytest

from brake_campaign.core.gc_pause import collector_paused


@pytest.fixture
def restored_collector():
    enabled = gc.isenabled()
    yield
    gc.unfreeze()
    if enabled:
        gc.enable()
    else:
        gc.disable()


def test_the_block_runs_without_the_collector_and_what_it_made_is_frozen(restored_collector):
    gc.enable()
    gc.unfreeze()
    with collector_paused():
        assert not gc.isenabled()
        kept = [[i] for i in range(1000)]  # tracked containers, as an import makes
    assert gc.isenabled()
    assert gc.get_freeze_count() >= len(kept)
    assert not any(gc.is_tracked(x) and x in gc.get_objects() for x in kept[:3])


def test_a_collector_paused_before_stays_paused_even_when_the_block_raises(
        restored_collector):
    gc.disable()
    with pytest.raises(RuntimeError, match="inside"), collector_paused():
        raise RuntimeError("inside")
    assert not gc.isenabled()
