"""Log-block planner: 26-byte blocks, 100 Hz, 16 blocks, compact substitution, budget."""
from __future__ import annotations

import pytest

from cfindi.errors import ConfigError
from cfindi.link.planner import (MAX_BLOCK_BYTES, Substitution, link_budget, period_for_rate,
                                 plan_blocks)

TOC = {f"stateEstimate.{n}": "float" for n in "x y z vx vy vz ax ay az qx qy qz qw roll pitch yaw".split()}
TOC.update({f"stateEstimateZ.{n}": "int16_t" for n in "x y z vx vy vz ax ay az".split()})
TOC["stateEstimateZ.quat"] = "uint32_t"
TOC.update({"gyro.x": "float", "gyro.y": "float", "gyro.z": "float", "motor.m1": "uint16_t",
            "pm.vbat": "float", "sys.canfly": "uint8_t"})
SUBS = tuple(Substitution((f"stateEstimate.{n}",), f"stateEstimateZ.{n}", lambda v: (v / 1000.0,))
             for n in "x y z vx vy vz ax ay az".split()) + (
    Substitution(tuple(f"stateEstimate.q{c}" for c in "xyzw"), "stateEstimateZ.quat",
                 lambda v: (0.0, 0.0, 0.0, 1.0)),)
STATE = [f"stateEstimate.{n}" for n in "x y z vx vy vz ax ay az qx qy qz qw".split()]


def test_full_state_fits_one_block_with_compact_variables():
    plan = plan_blocks(STATE, TOC, rate_hz=100, substitutions=SUBS)
    assert len(plan.blocks) == 1
    assert plan.blocks[0].nbytes == 9 * 2 + 4 == 22
    assert plan.blocks[0].period_ms == 10
    assert plan.packets_per_s == pytest.approx(100.0)
    assert plan.decode({"stateEstimateZ.x": 1234, "stateEstimateZ.quat": 0})["stateEstimate.x"] == 1.234
    assert plan.decode({"stateEstimateZ.quat": 0})["stateEstimate.qw"] == 1.0


def test_float_state_needs_three_blocks_each_within_26_bytes():
    plan = plan_blocks(STATE, TOC, rate_hz=100, substitutions=SUBS, prefer_compact=False)
    assert len(plan.blocks) == 2 + 1  # 13 floats = 52 bytes -> 6+6+1 floats
    assert all(b.nbytes <= MAX_BLOCK_BYTES for b in plan.blocks)
    assert sorted(v for b in plan.blocks for v, _ in b.variables) == sorted(STATE)
    assert plan.packets_per_s == pytest.approx(300.0)


def test_mixed_sizes_pack_first_fit_decreasing():
    names = ["gyro.x", "gyro.y", "gyro.z", "motor.m1", "pm.vbat", "sys.canfly"]
    plan = plan_blocks(names, TOC, rate_hz=50)
    assert len(plan.blocks) == 1 and plan.blocks[0].nbytes == 4 * 4 + 2 + 1
    assert plan.blocks[0].period_ms == 20


@pytest.mark.parametrize("rate", [101, 200, 0, -1, float("nan")])
def test_rates_outside_firmware_limits_are_refused(rate):
    with pytest.raises(ConfigError):
        period_for_rate(rate)


def test_period_rounds_to_10ms():
    assert period_for_rate(100) == 10
    assert period_for_rate(30) == 30
    assert period_for_rate(0.5) == 2000


def test_unknown_variable_is_refused_with_its_name():
    with pytest.raises(ConfigError, match="stateEstimate.nope"):
        plan_blocks(["stateEstimate.x", "stateEstimate.nope"], TOC, rate_hz=10)


def test_block_limit_counts_blocks_already_in_use():
    with pytest.raises(ConfigError, match="log blocks"):
        plan_blocks(STATE, TOC, rate_hz=100, prefer_compact=False, blocks_in_use=14)


def test_budget_adds_ping_and_setpoints_and_flags_overload():
    plan = plan_blocks(STATE, TOC, rate_hz=100, substitutions=SUBS)
    b = link_budget([plan], setpoint_rate_hz=100, kind="radio")
    assert b.downlink_packets_per_s == pytest.approx(110.0)
    assert b.uplink_packets_per_s == pytest.approx(110.0)
    assert b.ok
    heavy = [plan_blocks(STATE, TOC, rate_hz=100, prefer_compact=False)] * 2
    assert not link_budget(heavy, setpoint_rate_hz=100, kind="radio").ok
    assert "OVER BUDGET" in link_budget(heavy, setpoint_rate_hz=100).summary()
