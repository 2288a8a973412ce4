"""The vehicle-watchdog figures of the fault and kill runs: supervisor states timed by their
transition, so a late trace snapshot (a paused mock process) does not shift them."""
from __future__ import annotations

import math

from cfindi.reliability.mockhost import watchdog_times


def _snap(sim_t, sup, since, pwm=1, age=0.0, locked=False):
    return {"sim_t": sim_t, "sup": sup, "sup_since_t": since, "pwm": [pwm] * 4,
            "setpoint_age_ms": age, "locked": locked}


def test_transition_times_not_snapshot_times():
    # last setpoint at 10.0 s; the snapshot after 10.3 s comes 170 ms late (10.67 s)
    trace = [_snap(10.1, "FLYING", 5.0, age=100.0), _snap(10.3, "FLYING", 5.0, age=300.0),
             _snap(10.67, "WARNING_LEVEL_OUT", 10.52, age=670.0),
             _snap(12.2, "LOCKED", 12.04, pwm=0, age=2200.0, locked=True)]
    wd = watchdog_times(trace)
    assert math.isclose(wd["last_setpoint"], 10.0)
    assert math.isclose(wd["level_out"] - wd["last_setpoint"], 0.52)  # not 0.67
    assert math.isclose(wd["locked"] - wd["last_setpoint"], 2.04)
    assert math.isclose(wd["motors_off"], 12.04)  # cut by the lock transition


def test_motors_off_without_a_lock_is_the_snapshot_time_and_missing_is_nan():
    wd = watchdog_times([_snap(1.0, "FLYING", 0.5), _snap(1.2, "LANDED", 1.1, pwm=0)])
    assert wd["motors_off"] == 1.2 and math.isnan(wd["level_out"]) and math.isnan(wd["locked"])
    assert all(math.isnan(v) for v in watchdog_times([]).values())
