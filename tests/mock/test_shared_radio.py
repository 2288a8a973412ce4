"""Several Crazyflies on one Crazyradio (cfindi.mock.radio.SharedRadio): the radio's exchanges
per second are shared by its links, in turn; over real cflib the telemetry each vehicle gets
is capped by its share."""
from __future__ import annotations

import logging
import time

import pytest

from cfindi.errors import ConfigError
from cfindi.mock import start_many
from cfindi.mock.radio import RadioLink, SharedRadio

logging.getLogger("cflib").setLevel(logging.CRITICAL)


def _offer(links, rate_hz: float, seconds: float, step: float = 0.001):
    """Each link's vehicle produces one downlink packet every 1/rate_hz s for ``seconds``;
    returns the downlink packets delivered per link and their worst latency [s]."""
    got = [0] * len(links)
    worst = [0.0] * len(links)
    period, t, k = 1.0 / rate_hz, 0.0, 0
    while t < seconds:
        while k * period <= t:
            for link in links:
                link.downlink(k.to_bytes(4, "little"), ("h", 1), k * period)
            k += 1
        for i, link in enumerate(links):
            _, downs = link.run(t)
            for d, _a in downs:
                got[i] += 1
                worst[i] = max(worst[i], t - int.from_bytes(d, "little") * period)
        t += step
    return got, worst


def test_links_of_one_radio_share_its_exchanges_in_turn():
    radio = SharedRadio(1000.0)
    links = [RadioLink(seed=i, shared=radio) for i in range(2)]
    for link in links:  # a backlog on both: the radio is never idle
        for _ in range(2000):
            link.uplink(b"x", ("h", 1), 0.0)
    ups = [len(link.run(1.0)[0]) for link in links]
    assert sum(ups) == pytest.approx(1000, abs=2)  # the radio's budget, not 2 x 1000
    assert abs(ups[0] - ups[1]) <= 2  # round robin: half each
    alone = RadioLink(seed=5)
    for _ in range(2000):
        alone.uplink(b"x", ("h", 1), 0.0)
    assert len(alone.run(1.0)[0]) == pytest.approx(1000, abs=1)  # a radio of its own


def test_within_the_budget_everything_arrives_promptly_over_it_queues_grow():
    radio = SharedRadio(500.0)
    fit = [RadioLink(seed=i, shared=radio) for i in range(4)]  # 4 x 100 = 400 of 500/s
    got, worst = _offer(fit, 100.0, 2.0)
    assert min(got) >= 195 and max(worst) < 0.02
    radio = SharedRadio(500.0)
    over = [RadioLink(seed=i, shared=radio) for i in range(6)]  # 6 x 100 = 600 of 500/s
    got, worst = _offer(over, 100.0, 2.0)
    assert sum(got) <= 500 * 2.0 + 6  # capped by the radio
    assert min(worst) > 0.2  # the backlog grows: data gets old (stale telemetry on board)


def test_bad_budget_is_refused():
    for bad in (0.0, -5.0, float("nan"), float("inf")):
        with pytest.raises(ConfigError, match="radio budget"):
            SharedRadio(bad)


@pytest.mark.realtime  # two real-time mocks: wall-clock sample rates over a wall-clock budget
def test_telemetry_over_cflib_is_capped_by_the_shared_radio():
    """Two mocks on one radio, real cflib over UDP: at 1000 exchanges/s each gets its 100 Hz
    state stream; at 120/s shared by both each gets at most ~60 samples/s."""
    from cfindi.link import Vehicle
    from cfindi.offboard.controller import STATE_VARS

    mocks = start_many(2, base_port=0, speed="realtime", seed=1, radio_budget=1000.0)
    radio = mocks[0].server.faults.shared_radio
    assert radio is mocks[1].server.faults.shared_radio and len(radio.links) == 2
    vs = []
    try:
        vs = [Vehicle(m.uri, cache_dir=False).connect(20.0) for m in mocks]
        streams = [v.telemetry.subscribe(list(STATE_VARS), 100.0) for v in vs]

        def rate(seconds: float = 2.0) -> list[float]:
            n0 = [s.sequence for s in streams]
            t0 = time.monotonic()
            deadline = t0 + seconds
            while time.monotonic() < deadline:  # a fixed measuring window, not a sync wait
                streams[0].wait_next(streams[0].sequence, deadline - time.monotonic())
            dt = time.monotonic() - t0
            return [(s.sequence - a) / dt for s, a in zip(streams, n0)]

        assert min(rate()) > 85.0
        radio.set_budget(120.0)
        rate(1.0)  # the backlog of the change settles
        capped = rate()
        assert max(capped) < 65.0 and sum(capped) < 125.0, capped
    finally:
        for v in vs:
            v.close()
        for m in mocks:
            errors = m.errors
            m.stop()
            assert not errors, errors[0]


def test_cfindi_mock_radio_budget_option():
    """`cfindi mock --count 2 --radio-budget PPS` serves both on one radio and says so at exit;
    a bad budget and a budget across processes (--group-size) are refused (exit 2)."""
    import os
    import subprocess
    import sys

    from cfindi.cli.main import main

    env = {**os.environ, "PYTHONPATH": os.getcwd()}
    out = subprocess.run([sys.executable, "-m", "cfindi.cli.main", "mock", "--port", "0",
                          "--count", "2", "--radio-budget", "800", "--duration", "0.5"],
                         capture_output=True, text=True, timeout=90, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    assert len([ln for ln in out.stdout.splitlines() if ln.startswith("udp://")]) == 2
    assert "of 800/s budget" in out.stderr
    assert main(["mock", "--count", "2", "--radio-budget", "0"]) == 2
    assert main(["mock", "--count", "4", "--group-size", "2", "--radio-budget", "500"]) == 2
