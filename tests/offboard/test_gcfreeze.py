"""The heap freeze a flying control loop holds (cfindi.offboard.gcfreeze)."""
from __future__ import annotations

import gc

from cfindi.offboard import gcfreeze


def test_freeze_is_reference_counted_and_collects_new_garbage(monkeypatch):
    # start from an unfrozen heap even if a controller of an earlier test in this worker flies
    was = gcfreeze.users()
    gc.unfreeze()
    monkeypatch.setattr(gcfreeze, "_users", 0)
    keep = [[i] for i in range(1000)]  # noqa: F841 - alive at take-off: frozen
    gcfreeze.acquire()
    gcfreeze.acquire()  # a second vehicle in the same process
    try:
        frozen = gc.get_freeze_count()
        assert frozen >= 1000
        a: list = []
        a.append(a)  # a reference cycle created in flight
        del a
        assert gc.collect() >= 1  # still collected
        gcfreeze.release()
        assert gc.get_freeze_count() == frozen  # the other vehicle still flies
    finally:
        gcfreeze.release()
        gcfreeze.release()  # extra release is ignored
    assert gc.get_freeze_count() == 0 and gcfreeze.users() == 0
    if was:
        gc.freeze()
