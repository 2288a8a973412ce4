"""Link faults against both flight modes on the mock (its fault injection), measured.

Each flight runs against a fresh mock in its own process (cfindi.reliability.mockhost); the
vehicle's truth is sampled there at 100 Hz, so the numbers do not depend on the faulty link.
Numbers land in test-artifacts/reliability/faults_<mode>_*.json and docs/reliability.md.
"""
from __future__ import annotations

import pytest

from cfindi.reliability.faults import HOVER_LIMIT_M, run_abort, run_degraded

#: link faults (loss, latency, silence) against the real-time mock: wall-clock behaviour
pytestmark = pytest.mark.realtime

MODES = ("onboard", "offboard")


@pytest.mark.parametrize("mode", MODES)
def test_hover_under_loss_and_latency(mode, numbers):
    r = run_degraded(mode, window_s=2.0)
    numbers(f"faults_{mode}_degraded", r)
    assert r["status"] == "completed", r["reason"]
    assert r["failsafe_events"] == []  # degraded, not lost: no failsafe may fire
    assert r["mock_handler_errors"] == 0
    assert r["mock_dropped_in"] > 50 and r["mock_dropped_out"] > 50  # the loss was injected
    w = r["windows"]
    assert set(w) == {"clean", "loss20", "latency20", "loss20+latency20"}
    for name, win in w.items():
        assert win["truth_samples"] > 80, name
        assert not win["level_out_seen"], f"{name}: the vehicle's 500 ms watchdog fired"
        assert win["max_setpoint_age_ms"] < 250, name
    # the requirement: hover within 10 cm under loss + latency (both modes are held to it)
    assert w["loss20+latency20"]["max_dev_m"] < HOVER_LIMIT_M
    assert w["loss20"]["max_dev_m"] < HOVER_LIMIT_M and w["latency20"]["max_dev_m"] < HOVER_LIMIT_M
    # telemetry really was degraded: two 100 Hz blocks aligned -> ~(0.8)^2 of the samples
    assert 40 < w["loss20"]["telemetry_samples_per_s"] < 80
    assert w["clean"]["telemetry_samples_per_s"] > 90


@pytest.mark.parametrize("case", ("silence1s", "permanent"))
@pytest.mark.parametrize("mode", MODES)
def test_link_loss_ends_in_a_landing_or_stop_with_nothing_left_running(mode, case, numbers):
    r = run_abort(mode, case)
    numbers(f"faults_{mode}_{case}", r)
    assert r["status"] == "aborted", r["reason"]
    assert r["detect_s"] is not None and r["detect_s"] < 0.5  # failsafe within 0.5 s
    assert r["failsafe_events"][0][1] == "hover"
    assert r["final"]["pwm"] == [0, 0, 0, 0]
    assert r["final"]["pos"][2] > -0.02  # on the ground
    assert r["sockets_left"] == 0  # every socket the ground station opened is closed
    assert r["threads_left"] == []  # D7 regression: the reconnect no longer outlives the mission
    if case == "permanent":
        # nothing reaches the vehicle: its own watchdog (fw supervisor, sim clock) takes over:
        # level-out at 500 ms, motors off + locked at 2 s after the last setpoint
        assert r["failsafe_events"][-1][1] == "stopped"
        assert 0.45 < r["level_out_after_last_setpoint_s"] < 0.65
        assert 1.95 < r["motors_off_after_last_setpoint_s"] < 2.15
        assert 1.95 < r["locked_after_last_setpoint_s"] < 2.15
        assert r["final"]["locked"] is True
    if case == "silence1s":
        # the link comes back after 1 s: the ground station reconnects and lands the vehicle
        # (D2/D8 regression: before, a 0.5 m free fall by the firmware's 2 s cut-off at 3.1 m/s,
        # or motors cut mid-air by the discarded link's zero setpoint, 1.5-2.3 m/s)
        assert r["touchdown_speed_m_s"] < 1.5, r
        assert r["touchdown_after_inject_s"] > 2.5  # a commanded descent, not a drop
