"""Shared pytest configuration: offscreen Qt, seeded randomness."""
from __future__ import annotations

import os

import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")


@pytest.fixture
def mock_factory():
    """Make in-process mocks (ephemeral UDP port by default); stops them and checks that none
    recorded a handler error."""
    from mock import MockCrazyflie

    made: list[MockCrazyflie] = []

    def make(**kw) -> MockCrazyflie:
        kw.setdefault("port", 0)
        m = MockCrazyflie(**kw)
        made.append(m)
        return m

    yield make
    for m in made:
        errors = m.errors
        m.stop()
        assert not errors, errors[0]
