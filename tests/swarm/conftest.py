"""Swarm fixtures: N real-time in-process mocks in one shared world (real cflib over UDP)."""
from __future__ import annotations

import logging

import pytest

from cfindi import frames
from cfindi.mock import start_many

logging.getLogger("cflib").setLevel(logging.CRITICAL)


@pytest.fixture
def world_mocks():
    """``world_mocks(swarm_mission)`` -> mocks placed at the vehicles' starts (shared world);
    stopped at teardown, and none may have recorded a handler error."""
    made = []

    def make(sm, **kw):
        starts = [tuple(frames.ned_to_enu(v.start_ned)) for v in sm.vehicles]
        ms = start_many(len(starts), base_port=0, speed="realtime", starts=starts, seed=1, **kw)
        made.extend(ms)
        return ms

    yield make
    for m in made:
        errors = m.errors
        m.stop()
        assert not errors, errors[0]
