"""Fixtures: an in-process mock Crazyflie on an ephemeral UDP port, and a connected Vehicle."""
from __future__ import annotations

import pytest

from cfindi.mock import MockCrazyflie


@pytest.fixture
def mock_cf():
    m = MockCrazyflie(port=0, speed="realtime", seed=1)
    yield m
    m.stop()


@pytest.fixture
def vehicle(mock_cf, tmp_path):
    from cfindi.link import Vehicle

    v = Vehicle(mock_cf.uri, cache_dir=tmp_path / "toc")
    v.connect(timeout=10.0)
    yield v
    v.close()
