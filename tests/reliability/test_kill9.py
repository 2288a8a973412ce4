"""kill -9 of `cfindi fly` (its own process) mid-mission against a mock in a third process."""
from __future__ import annotations

import pytest

from cfindi.reliability.kill import run_kill

#: kill -9 of a real ground-station process against the real-time mock (wall clock)
pytestmark = pytest.mark.realtime


def test_sigkill_ground_station_log_readable_and_vehicle_fails_safe(tmp_path, numbers):
    r = run_kill(tmp_path, mode="offboard", airborne_s=2.0)
    numbers("kill9", r)
    assert r["exit_signal"] == 9
    # the flight log: readable, marked incomplete, rows up to (at most) ~1 s before the kill
    assert r["log_truncated"] and not r["log_complete_flag"]
    assert r["log_rows"] > 200 and r["log_time_increasing"]
    assert r["log_last_row_before_kill_s"] < 1.0
    # the vehicle's own watchdog: level-out at 500 ms, motors off + locked at 2 s
    assert abs(r["last_setpoint_before_kill_s"]) < 0.1
    assert 0.45 < r["level_out_after_last_setpoint_s"] < 0.65
    assert r["roll_pitch_max_during_level_out_deg"] < 5.0
    assert 1.95 < r["motors_off_after_last_setpoint_s"] < 2.15
    assert 1.95 < r["locked_after_last_setpoint_s"] < 2.15
    assert r["final"]["pwm"] == [0, 0, 0, 0] and r["final"]["locked"]
    assert r["final"]["pos"][2] > -0.02  # it came down
