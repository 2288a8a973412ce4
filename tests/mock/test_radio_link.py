"""The radio link model: raw packet errors become latency (connect, hover); raw datagram loss
stays a stress test (cflib never resends over UDP, so its handshake stalls)."""
from __future__ import annotations

import pytest

from cfindi.errors import ConfigError
from cfindi.mock.faults import FaultConfig, Faults
from cfindi.mock.process import MockProcess
from cfindi.mock.radio import ARC, EXCHANGE_S, RadioLink

LOSSY = ("--loss-in", "0.2", "--loss-out", "0.2")


def _drive(link: RadioLink, n: int, per: float) -> tuple[int, list[float]]:
    """n uplink packets, one per 5 ms; returns (delivered, latencies [s])."""
    delivered, lat = 0, []
    t = 0.0
    for i in range(n):
        link.uplink(bytes((i & 0xFF,)), ("h", 1), t)
        end = t + 0.005
        while True:
            nxt = link.next_event()
            if nxt > end:
                break
            ups, _ = link.run(nxt)
            for _d, _a, tu in ups:
                delivered += 1
                lat.append(tu - t)
        t = end
    return delivered, lat


def test_retries_turn_packet_errors_into_latency():
    clean = RadioLink(seed=1)
    n, lat = _drive(clean, 400, 0.0)
    assert n == 400 and max(lat) == pytest.approx(EXCHANGE_S)
    lossy = RadioLink(0.2, 0.2, seed=1)
    n, lat = _drive(lossy, 400, 0.2)
    assert n == 400  # residual loss needs 100 failed exchanges in a row: none
    assert sum(lat) / len(lat) > EXCHANGE_S  # retries cost time ...
    assert max(lat) < 0.02  # ... a few ms, not a lost packet
    # attempt failure 1 - 0.8 * 0.8 = 0.36: about 0.36 / 0.64 retries per delivered exchange
    retries = lossy.stats["attempts"] - lossy.stats["exchanges"]
    assert 0.4 < retries / lossy.stats["exchanges"] < 0.75
    assert lossy.stats["attempts"] <= (ARC + 1) * (lossy.stats["exchanges"]
                                                   + lossy.stats["failed_exchanges"])


def test_packet_budget_of_one_radio():
    link = RadioLink(seed=2)
    for i in range(2000):  # a burst: the sender is never refused, packets wait their turn
        link.uplink(b"x", ("h", 1), 0.0)
    first, _ = link.run(1.0)
    assert len(first) == pytest.approx(1.0 / EXCHANGE_S, abs=1)  # 1000 packets in 1 s
    rest, _ = link.run(2.5)
    assert len(first) + len(rest) == 2000  # the rest, none lost


def test_fault_config_link_model_is_checked():
    with pytest.raises(ConfigError):
        FaultConfig(link="carrier-pigeon").validate()
    f = Faults(FaultConfig(0.2, 0.2, link="radio"))
    assert f.radio is not None and f.active
    f.update(loss_in=0.0, loss_out=0.0)
    assert f.radio.per_up == 0.0  # sim.lossIn/lossOut change the radio's PER at run time


@pytest.mark.realtime  # the radio model retries on wall time; hover under its latency
def test_connect_and_hover_within_10_cm_at_20_percent_per_with_the_radio_model(tmp_path):
    from cfindi.cli.cmd_fly import fly
    from cfindi.mission.spec import load_mission

    with MockProcess(controller=3, seed=4, timeout=60.0, extra_args=LOSSY) as proc:
        rep = fly(load_mission("missions/hover.toml"), uri=proc.uri, mode="offboard",
                  out=str(tmp_path), quiet=True)
    assert rep.status == "completed", rep.reason
    print("radio model, 20 % PER:", rep.summary, rep.loop)
    assert rep.summary["hover_max_error_m"] < 0.10


def test_raw_datagram_loss_stalls_cflib_and_the_connect_is_refused():
    """20 % raw loss: a dropped handshake datagram is never resent (cflib over UDP), so the
    connection does not complete: a clear LinkError, nothing is flown."""
    from cfindi.errors import LinkError
    from cfindi.link.vehicle import Vehicle

    with MockProcess(controller=3, seed=4, timeout=60.0,
                     extra_args=LOSSY + ("--link-model", "raw")) as proc:
        veh = Vehicle(proc.uri)
        try:
            with pytest.raises(LinkError):
                veh.connect(timeout=8.0)
        finally:
            veh.close()


@pytest.mark.parametrize("argv, expect", [
    ([], "raw"), (["--latency-ms", "2"], "raw"), (["--loss-in", "0.2"], "radio"),
    (["--loss-out", "0.1", "--link-model", "raw"], "raw"), (["--link-model", "radio"], "radio"),
])
def test_cli_link_model_default_meaning_of_loss(argv, expect):
    import argparse

    from cfindi.mock.cli import add_mock_arguments, link_model

    p = argparse.ArgumentParser()
    add_mock_arguments(p)
    assert link_model(p.parse_args(argv)) == expect
