"""Firmware names (counts, defaults, sources), parameter store, and the output chain by hand."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cfindi.errors import ParamError
from cfindi.fw import names as N
from cfindi.fw import power
from cfindi.fw.indi_layout import LOG_SLOT, FS_BODY
from cfindi.fw.params import FwParams


def test_counts_defaults_and_sources() -> None:
    assert len(N.CTRL_INDI_PARAMS) == 18 and len(N.POS_CTRL_INDI_PARAMS) == 7
    assert len(N.CTRL_INDI_LOGS) == 28 and len(N.POS_CTRL_INDI_LOGS) == 38
    p = N.PARAM_BY_NAME
    assert p["ctrlINDI.g1_p"].default == 0.0066146 and p["ctrlINDI.g2"].default == 0.000043475
    assert p["ctrlINDI.outerLoopActive"].ctype == "uint8_t" and p["ctrlINDI.outerLoopActive"].default == 1
    assert p["posCtrlIndi.pq_clamping"].default == 10.0 and p["posCtrlIndi.K_dxi_z"].default == 5.0
    assert p["stabilizer.controller"].ctype == "uint8_t" and N.CONTROLLER_INDI == 3
    assert p["posCtlPid.thrustBase"].default == 36000 and p["pid_rate.roll_kp"].default == 250.0
    for spec in N.ALL_PARAMS + N.PID_PARAMS:
        assert spec.source and spec.unit and spec.name.count(".") == 1
    names = [s.name for s in N.ALL_PARAMS + N.PID_PARAMS]
    assert len(names) == len(set(names))
    assert "ctrlINDI.rate_d[1]" in N.LOG_BY_NAME  # brackets are part of the TOC name
    assert N.K_THR == 0.0002473 and N.MAX_THRUST == 60000.0


def test_every_indi_log_has_a_state_slot_and_the_r_rate_bug() -> None:
    assert set(LOG_SLOT) == {v.name for v in N.INDI_LOGS}
    assert LOG_SLOT["ctrlINDI.r_roll"] == LOG_SLOT["ctrlINDI.r_pitch"] == LOG_SLOT["ctrlINDI.r_yaw"] == FS_BODY


def test_param_store() -> None:
    s = FwParams()
    assert s.get("ctrlINDI.g1_p") == float(np.float32(0.0066146))  # float32 like the firmware
    v = s.set("ctrlINDI.g1_p", 0.1)
    assert v == float(np.float32(0.1)) and v != 0.1  # stored as float32, as on board
    assert s.set("ctrlINDI.outerLoopActive", 0) == 0
    before = s.version
    for bad in (float("nan"), float("inf"), "abc", None):
        with pytest.raises(ParamError):
            s.set("ctrlINDI.g1_q", bad)
    with pytest.raises(ParamError):
        s.set("ctrlINDI.outerLoopActive", 256)
    with pytest.raises(ParamError):
        s.set("ctrlINDI.outerLoopActive", 0.5)
    with pytest.raises(ParamError):
        s.set("ctrlINDI.nope", 1.0)
    with pytest.raises(ParamError):  # atomic update
        s.update({"ctrlINDI.g1_r": 0.5, "ctrlINDI.g2": float("nan")})
    assert s.get("ctrlINDI.g1_r") == float(np.float32(0.001497)) and s.version == before
    vec = s.vector(("ctrlINDI.g1_p", "ctrlINDI.g1_q"))
    assert vec[0] == v and not vec.flags.writeable
    s.reset_defaults()
    assert s.get("ctrlINDI.g1_p") == pytest.approx(0.0066146, rel=1e-7)


def test_legacy_mixer_by_hand() -> None:
    # r = (int16)(1001/2) = 500, p = (int16)(-301/2) = -150 (toward zero), y = -7
    m = power.mix_legacy(30000.7, 1001, -301, -7)
    assert m.tolist() == [int(30000.7 - 500 - 150 - 7), int(30000.7 - 500 + 150 + 7),
                          int(30000.7 + 500 + 150 - 7), int(30000.7 + 500 - 150 + 7)]
    assert m.tolist() == [29343, 29657, 30643, 30357]
    # roll/pitch/yaw are int16 first: 123.9 -> 123, -123.9 -> -123
    assert power.to_int16(np.array([123.9, -123.9, 40000.0])).tolist() == [123, -123, 32767]
    out = np.empty(4)
    power.mix_legacy_kernel(30000.7, 1001.0, -301.0, -7.0, out)
    assert out.tolist() == [29343.0, 29657.0, 30643.0, 30357.0]


def test_battery_compensation_threshold_and_cubic() -> None:
    vb = 3.9
    assert power.battery_compensate(6999, vb) == 0  # f < THRUST_MIN: 6999*0.12/65535 < 0.0128176
    assert power.battery_compensate(7001, vb) > 0
    assert power.battery_compensate(40000, 1.9) == 0  # supply below 2 V
    for c in (7001, 20000, 39668, 60000):
        pwm = int(power.battery_compensate(c, vb))
        vm = pwm / 65535 * vb
        c0, c1, c2, c3 = N.VMOTOR2THRUST
        thrust = c0 + c1 * vm + c2 * vm**2 + c3 * vm**3
        assert thrust == pytest.approx(c / 65535 * 0.12, abs=3e-6)  # ≤ 1 PWM count of truncation
    # lower battery -> larger PWM for the same thrust
    assert power.battery_compensate(30000, 3.5) > power.battery_compensate(30000, 4.2)


def test_battery_compensation_matches_plant_actuator_map() -> None:
    from cfindi.dynamics import actuators
    from cfindi.params.vehicle import load_vehicle

    veh = load_vehicle("cf21")
    c = np.array([6999.0, 7001.0, 25000.0, 50000.0])
    ours = power.battery_compensate(c, 3.8).astype(float)
    theirs = actuators.battery_compensate(c, veh, 3.8)
    np.testing.assert_allclose(ours, np.trunc(theirs), atol=1.0)


def test_cap_keeps_differential() -> None:
    assert power.cap(np.array([70000, 60000, 50000, 40000])).tolist() == [65535, 55535, 45535, 35535]
    assert power.cap(np.array([-100, 10, 20, 30])).tolist() == [0, 10, 20, 30]  # idle floor 0
    req, pwm = power.power_chain(60000.0, 20000, 0, 0, 4.2)
    assert pwm.max() <= 65535 and (req[2] - req[0]) == pytest.approx(pwm[2] - pwm[0])


def test_vbat_filter_time_constant() -> None:
    v = 4.2
    for _ in range(100):
        v = power.vbat_filter(v, 3.7)
    assert v == pytest.approx(3.7 + 0.5 * (1 - 0.01) ** 100, rel=1e-12)
    assert (v - 3.7) / 0.5 == pytest.approx(math.exp(-1), abs=0.01)  # τ ≈ 100 ms at 1 kHz
