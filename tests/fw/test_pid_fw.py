"""Firmware PID baseline by hand, and short closed loops of both firmware-form controllers."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.control.base import Controller, pack_measurement, pack_reference
from cfindi.fw import indi_layout as L
from cfindi.fw import names as N
from cfindi.fw import pid as P
from cfindi.fw.indi import FirmwareINDI
from cfindi.fw.pid_controller import FirmwarePID


def _inputs(att=(0.0, 0.0, 0.0), gyro=(0.0, 0.0, 0.0), pos=(0.0, 0.0, 1.0)) -> np.ndarray:
    fi = np.zeros(L.N_FI)
    fi[L.FI_POS:L.FI_POS + 3] = pos
    fi[L.FI_ATT:L.FI_ATT + 3] = att
    fi[L.FI_GYRO:L.FI_GYRO + 3] = gyro
    fi[L.FI_ACC + 2] = 1.0
    fi[L.FI_VBAT] = 4.0
    return fi


def _rpyt(roll=0.0, pitch=0.0, yaw=0.0, thrust=30000.0) -> np.ndarray:
    sp = np.zeros(L.N_FSP)
    sp[L.FSP_MODE:L.FSP_MODE + 6] = (0, 0, 0, N.MODE_ABS, N.MODE_ABS, N.MODE_ABS)
    sp[L.FSP_ATT:L.FSP_ATT + 3] = (roll, pitch, yaw)
    sp[L.FSP_THRUST] = thrust
    return sp


def test_first_attitude_step_by_hand() -> None:
    c = FirmwarePID()
    assert isinstance(c, Controller)
    s = c.init()
    fi = _inputs(att=(1.0, 2.0, 10.0), gyro=(3.0, -4.0, 5.0))
    sp = _rpyt(roll=5.0, pitch=-2.0, yaw=20.0)
    c.tick(s, fi, sp)  # step 1: mode change -> PIDs reset to the measured state
    c.tick(s, fi, sp)  # step 2: attitude + rate PID
    dt = 1.0 / 500.0
    # attitude PID (P + I; D on the measurement, which has not moved since the reset)
    err = np.array([5.0 - 1.0, -2.0 - 2.0, 20.0 - 10.0])
    rate_des = np.array([6.0, 6.0, 6.0]) * err + np.array([3.0, 3.0, 1.0]) * err * dt
    np.testing.assert_allclose(s[P.PS_RATEDES:P.PS_RATEDES + 3], rate_des, rtol=2e-6)
    # rate PID: measured (gx, −gy, gz) = (3, 4, 5); prev measurement 0 after the reset -> D kicks
    meas = np.array([3.0, 4.0, 5.0])
    e = rate_des - meas
    kp, ki, kd = np.array([250.0, 250.0, 120.0]), np.array([500.0, 500.0, 16.7]), np.array([2.5, 2.5, 0])
    out = kp * e + ki * np.clip(e * dt, -np.array([33.3, 33.3, 166.7]), [33.3, 33.3, 166.7]) \
        - kd * meas / dt
    expect = np.trunc(np.clip(out, -32767, 32767))
    expect[2] = -expect[2]  # control.yaw = −yawOutput (NED sense)
    np.testing.assert_allclose(c.control(s)[1:], expect, atol=1.0)  # float32 gains: ±1 count
    assert c.control(s)[0] == 30000.0


def test_signs_and_zero_thrust() -> None:
    c = FirmwarePID()
    s = c.init()
    for _ in range(2):
        c.tick(s, _inputs(att=(0, 0, 0)), _rpyt(roll=10.0, pitch=10.0, yaw=10.0))
    ctl = c.control(s)
    # + roll (right wing down) and + legacy pitch (nose up) -> positive commands; ENU yaw +10°
    # (CCW) -> negative NED yaw command
    assert ctl[1] > 0 and ctl[2] > 0 and ctl[3] < 0
    pwm = c.pwm(s).astype(int)
    assert pwm[2] + pwm[3] > pwm[0] + pwm[1]  # left motors (M3, M4) up for + roll
    for _ in range(2):
        c.tick(s, _inputs(att=(0, 0, 33.0)), _rpyt(thrust=0.0))
    assert c.control(s).tolist() == [0.0, 0.0, 0.0, 0.0] and c.pwm(s).tolist() == [0, 0, 0, 0]
    assert c.log_value(s, "controller.yaw") == 33.0  # yaw reference := state yaw


@pytest.mark.parametrize("ctrl_cls", [FirmwareINDI, FirmwarePID])
def test_closed_loop_hover_and_step(ctrl_cls) -> None:
    """Short physical check on the cf21 plant (PWM -> rotor speed via the plant's maps)."""
    from cfindi.dynamics import actuators, plant
    from cfindi.dynamics.state import hover_state
    from cfindi.params.vehicle import load_vehicle

    veh = load_vehicle("cf21")
    c = ctrl_cls()
    x = hover_state(veh, (0.0, 0.0, -1.0))
    sf = np.array([0.0, 0.0, -veh.gravity])
    s = c.init(meas=pack_measurement(x[0:3], x[3:6], x[6:10], x[10:13], sf, None, 4.0))
    ref = pack_reference(pos=np.array([0.3, 0.0, -1.0]))
    xs = []
    for _ in range(5000):
        m = pack_measurement(x[0:3], x[3:6], x[6:10], x[10:13], sf, None, 4.0)
        s, pwm = c.step(s, m, ref)
        w = actuators.thrust_to_rotor_speed(actuators.pwm_to_thrust(pwm, veh, 4.0), veh)
        x = plant.step(x, w, 1e-3, params=veh)
        sf = plant.specific_force(x, w, params=veh)
        xs.append(x[:3].copy())
    xs = np.array(xs)
    assert abs(xs[-1, 0] - 0.3) < 0.02 and abs(xs[-1, 2] + 1.0) < 0.03
    assert xs[:, 0].max() < 0.3 * 1.10  # ≤ 10 % overshoot
    assert np.abs(xs[:, 1]).max() < 0.01


def test_pid_batch_equals_loop() -> None:
    c = FirmwarePID()
    rng = np.random.default_rng(2)
    fi = np.stack([_inputs(att=rng.normal(size=3) * 5, gyro=rng.normal(size=3) * 20,
                           pos=rng.normal(size=3)) for _ in range(4)])
    sp = np.stack([_rpyt(*(rng.normal(size=3) * 5)) for _ in range(4)])
    S = c.init((4,))
    for _ in range(12):
        c.tick(S, fi, sp)
    for k in range(4):
        s = c.init()
        for _ in range(12):
            c.tick(s, fi[k], sp[k])
        np.testing.assert_array_equal(S[k], s)
