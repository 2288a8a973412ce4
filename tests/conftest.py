"""Shared pytest configuration: offscreen Qt, seeded randomness."""
from __future__ import annotations

import os

import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")


@pytest.fixture
def mock_factory():
    """Make in-process mocks (ephemeral UDP port by default); stops them and checks that none
    recorded a handler error."""
    from cfindi.mock import MockCrazyflie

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


#: the longest tests start first, longest first (wall times measured 2026-12-17, load ~2-9), so
#: a worker is not left with one at the end while the other idles (xdist hands out tests in
#: collection order). A scheduling hint only: a name not found changes nothing.
LONGEST_FIRST = (
    "tests/test_demo.py::",  # ~80 s, realtime
    "tests/ui/test_tune.py::test_tune_panel_end_to_end",  # 37 s, realtime
    "tests/bench/test_bench_sim.py::test_bench_sim_quick_smoke",  # 33 s
    "tests/mission/test_cli_fly.py::test_ctrl_c_lands_and_exits_1",  # 34 s, realtime
    "tests/mock/test_radio_link.py::test_connect_and_hover",  # 33 s, realtime
    "tests/mission/test_fly_mock.py::test_link_loss_failsafe",  # 30 s, realtime
    "tests/ui/test_app.py::test_cfindi_gui_with_embedded_mock",  # 29 s, realtime
    "tests/tune/test_tune_mock.py::",  # 18 s setup + 12 s
    "tests/tune/test_presets_mock.py::",  # 18 s
)


def _longest_first(nodeid: str) -> int:
    return next((i for i, p in enumerate(LONGEST_FIRST) if nodeid.startswith(p)),
                len(LONGEST_FIRST))


def pytest_collection_modifyitems(config, items) -> None:
    """The longest tests first (:data:`LONGEST_FIRST`); ``hardware`` tests run only when the
    ``-m`` expression names them (an explicit ``-m "not realtime"`` replaces the
    ``-m 'not hardware'`` of the pytest config)."""
    items.sort(key=lambda it: _longest_first(it.nodeid))  # stable: the rest keep their order
    if "hardware" in (config.option.markexpr or ""):
        return
    skip = pytest.mark.skip(reason="needs a real Crazyflie: select with -m hardware")
    for item in items:
        if item.get_closest_marker("hardware") is not None:
            item.add_marker(skip)


_RERUNS: list[tuple[str, str]] = []


def pytest_runtest_logreport(report) -> None:
    """Keep why a test needed its rerun (pytest-rerunfailures only names it)."""
    if report.outcome == "rerun":
        _RERUNS.append((report.nodeid, report.longreprtext))


def pytest_terminal_summary(terminalreporter) -> None:
    """Print the first failure of every rerun test: flaky tests get diagnosed, not ignored."""
    if not _RERUNS:
        return
    terminalreporter.section("why tests were rerun (first failure, tail)")
    for nodeid, text in _RERUNS:
        terminalreporter.write_line(f"--- {nodeid}")
        for line in text.strip().splitlines()[-25:]:
            terminalreporter.write_line("    " + line)


#: the lockstep clocks' settle wait in tests [s of wall time without progress of a blocked
#: participant] (the library default is 1 s). A participant legitimately waits on other
#: threads' work: the mission runner joins / syncs its flight recorder's writer thread at the
#: end of a step; on a loaded machine (shake run, load average 12-19) that took > 1 s twice
#: (test_heading, test_short_demo: settle_timeouts 1). A longer wait keeps such runs
#: deterministic (time does not advance meanwhile) and costs nothing when nobody is blocked.
SETTLE_S = 5.0


@pytest.fixture
def lockstep_pair(mock_factory):
    """``lockstep_pair(seed=1, **kw) -> (mock, clock)``: a lockstep mock and a fresh
    :class:`~cfindi.clock.LockstepClock` (settle wait :data:`SETTLE_S`) to fly it with
    (docs/lockstep.md); the clock is checked at teardown: no settle timeout (a test that had one
    was not guaranteed deterministic)."""
    from cfindi.clock import LockstepClock

    clocks: list[LockstepClock] = []

    def make(seed: int = 1, **kw):
        clk = LockstepClock(settle_s=SETTLE_S)
        clocks.append(clk)
        return mock_factory(speed="lockstep", seed=seed, **kw), clk

    yield make
    for clk in clocks:
        clk.detach()
        assert clk.settle_timeouts == 0, "a participant blocked outside the clock"
