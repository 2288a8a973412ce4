"""Firmware-form INDI against hand-computed steps (firmware-indi.md §1.2, §2.1, §4.2-4.3)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cfindi.control.filters import butterworth2_fw_coeffs
from cfindi.fw import indi_layout as L
from cfindi.fw import names as N
from cfindi.fw import power
from cfindi.fw.indi import FirmwareINDI

R = math.radians
B0 = butterworth2_fw_coeffs(8.0, 0.002)[0]


def _inputs(att=(0.0, 0.0, 0.0), gyro=(0.0, 0.0, 0.0), acc=(0.0, 0.0, 1.0), pos=(0, 0, 1.0),
            vel=(0, 0, 0), vbat=4.2) -> np.ndarray:
    fi = np.zeros(L.N_FI)
    fi[L.FI_POS:L.FI_POS + 3] = pos
    fi[L.FI_VEL:L.FI_VEL + 3] = vel
    fi[L.FI_ATT:L.FI_ATT + 3] = att
    fi[L.FI_GYRO:L.FI_GYRO + 3] = gyro
    fi[L.FI_ACC:L.FI_ACC + 3] = acc
    fi[L.FI_VBAT] = vbat
    return fi


def _rpyt(roll=0.0, pitch=0.0, yaw=0.0, thrust=30000.0, yaw_mode=N.MODE_ABS, yaw_rate=0.0):
    sp = np.zeros(L.N_FSP)
    sp[L.FSP_MODE:L.FSP_MODE + 6] = (0, 0, 0, N.MODE_ABS, N.MODE_ABS, yaw_mode)
    sp[L.FSP_ATT:L.FSP_ATT + 3] = (roll, pitch, yaw)
    sp[L.FSP_RATE + 2] = yaw_rate
    sp[L.FSP_THRUST] = thrust
    return sp


def _position(pos=(0.0, 0.0, 1.0), yaw=0.0):
    sp = np.zeros(L.N_FSP)
    sp[L.FSP_MODE:L.FSP_MODE + 6] = (1, 1, 1, 0, 0, 1)
    sp[L.FSP_POS:L.FSP_POS + 3] = pos
    sp[L.FSP_ATT + 2] = yaw
    return sp


@pytest.fixture()
def ctrl() -> FirmwareINDI:
    return FirmwareINDI()


def test_first_attitude_step_by_hand(ctrl) -> None:
    s = ctrl.init()
    fi = _inputs(att=(2.0, -3.0, 40.0), gyro=(10.0, -20.0, 5.0))
    sp = _rpyt(roll=5.0, pitch=-4.0, yaw=30.0, thrust=30000.0)
    ctrl.tick(s, fi, sp)  # step 1: odd, no INDI update
    assert np.all(s[L.FS_UIN:L.FS_UIN + 3] == 0.0)
    ctrl.tick(s, fi, sp)  # step 2: the INDI runs
    lg = ctrl.logs(s)
    body = np.array([R(10.0), R(20.0), -R(5.0)])  # p = gx, q = -gy, r = -gz
    rate_des = 5.0 * np.array([R(5.0) - R(2.0), R(-4.0) - R(-3.0), -R(30.0) + R(40.0)])
    nu = 24.0 * (rate_des - body)
    rate_d = B0 * body * 500.0  # filter history zero: Ω_f = b0·Ω, Ω̇_f = Ω_f·500
    g = (0.0066146, 0.0052125, 0.001497, 0.000043475)
    du = np.array([(nu[0] - rate_d[0]) / g[0], (nu[1] - rate_d[1]) / g[1],
                   (nu[2] - rate_d[2]) / (g[2] + g[3])])
    u_in = np.clip(du, -32000, 32000)  # u_f = 0 (u_act was 0)
    f32 = 2e-6  # parameters are float32
    np.testing.assert_allclose([lg[f"ctrlINDI.ang_accel_ref_{a}"] for a in "pqr"], nu, rtol=f32)
    np.testing.assert_allclose([lg[f"ctrlINDI.rate_d[{i}]"] for i in range(3)], rate_d, rtol=f32)
    np.testing.assert_allclose([lg[f"ctrlINDI.du_{a}"] for a in "pqr"], du, rtol=f32)
    np.testing.assert_allclose([lg[f"ctrlINDI.cmd_{a}"] for a in ("roll", "pitch", "yaw")], u_in,
                               rtol=f32)
    np.testing.assert_allclose([lg[f"ctrlINDI.u_act_dyn_{a}"] for a in "pqr"], 0.03149 * u_in,
                               rtol=f32)
    assert lg["ctrlINDI.r_pitch"] == lg["ctrlINDI.r_roll"] == pytest.approx(R(10.0))  # log bug
    assert lg["ctrlINDI.n_r"] == pytest.approx(-R(30.0))
    # output chain: int16 truncation, legacy mixer, battery compensation (V filtered from 4.2)
    ctl = ctrl.control(s)
    assert ctl[0] == 30000.0 and ctl[1:].tolist() == [float(int(v)) for v in u_in]
    vbat = 4.2 + 0.01 * (4.2 - 4.2)
    req = power.battery_compensate(power.mix_legacy(30000.0, int(u_in[0]), int(u_in[1]),
                                                    int(u_in[2])), vbat)
    assert ctrl.motor_req(s).tolist() == req.tolist()
    assert ctrl.pwm(s).tolist() == power.cap(req).tolist()


def test_outputs_held_on_odd_ticks_and_bound(ctrl) -> None:
    s = ctrl.init()
    fi = _inputs(gyro=(800.0, 0.0, 0.0))
    sp = _rpyt(thrust=30000.0)
    ctrl.tick(s, fi, sp)
    ctrl.tick(s, fi, sp)
    u = s[L.FS_UIN:L.FS_UIN + 3].copy()
    assert u[0] == -32000.0  # bound_ctrl_input
    ctrl.tick(s, _inputs(gyro=(-800.0, 0, 0)), sp)  # odd step: nothing recomputed
    np.testing.assert_array_equal(s[L.FS_UIN:L.FS_UIN + 3], u)


def test_low_thrust_reset_keeps_du_r(ctrl) -> None:
    s = ctrl.init()
    fi = _inputs(att=(0, 0, 40.0), gyro=(0.0, 0.0, 30.0))
    for _ in range(4):
        ctrl.tick(s, fi, _rpyt(thrust=30000.0))
    du_r = s[L.FS_DU + 2]
    assert du_r != 0.0
    ctrl.tick(s, fi, _rpyt(thrust=299.0))  # odd step 5: actuatorThrust still 30000 (500 Hz)
    assert s[L.FS_UIN + 2] != 0.0
    ctrl.tick(s, fi, _rpyt(thrust=299.0))  # step 6: thrust 299 < 300 -> reset
    assert np.all(s[L.FS_UIN:L.FS_UIN + 3] == 0) and np.all(s[L.FS_UACT:L.FS_UACT + 3] == 0)
    assert np.all(s[L.FS_NU:L.FS_NU + 3] == 0)
    assert s[L.FS_DU + 2] != 0.0  # du (and the G2 memory du_r[k−1]) is not cleared
    assert ctrl.control(s)[1:].tolist() == [0.0, 0.0, 0.0]
    ctrl.tick(s, fi, _rpyt(thrust=0.0))  # step 7 (odd): actuatorThrust still 299
    assert ctrl.log_value(s, "ctrlINDI.n_r") == pytest.approx(-R(0.0))
    ctrl.tick(s, fi, _rpyt(thrust=0.0))  # thrust == 0: yaw reference := -state.yaw in DEGREES
    assert ctrl.log_value(s, "ctrlINDI.n_r") == -40.0
    assert ctrl.pwm(s).tolist() == [0, 0, 0, 0]


def test_filt_cutoff_only_applied_at_init(ctrl) -> None:
    s = ctrl.init()
    c8 = s[L.FS_COEF_PQ:L.FS_COEF_PQ + 5].copy()
    np.testing.assert_allclose(c8, butterworth2_fw_coeffs(8.0, 0.002), rtol=1e-7)
    ctrl.params.set("ctrlINDI.filt_cutoff", 20.0)
    ctrl.tick(s, _inputs(gyro=(5, 5, 5)), _rpyt())
    np.testing.assert_array_equal(s[L.FS_COEF_PQ:L.FS_COEF_PQ + 5], c8)  # no effect in flight
    ctrl.reinit(s)  # stabilizer.controller written -> controllerINDIInit
    np.testing.assert_allclose(s[L.FS_COEF_PQ:L.FS_COEF_PQ + 5],
                               butterworth2_fw_coeffs(20.0, 0.002), rtol=1e-7)
    np.testing.assert_allclose(s[L.FS_COEF_R:L.FS_COEF_R + 5], c8)  # filt_cutoff_r unchanged
    # gains act at the next attitude step
    ctrl.params.set("ctrlINDI.ref_rate_p", 48.0)
    ctrl.tick(s, _inputs(gyro=(10, 0, 0)), _rpyt())
    ctrl.tick(s, _inputs(gyro=(10, 0, 0)), _rpyt())
    assert s[L.FS_NU] == pytest.approx(-48.0 * R(10.0))


@pytest.mark.parametrize("rate,expect", [(0.0, 45.0 * (math.pi / 180) ** 21), (90.0, 3.2e-3)])
def test_yaw_rate_reference_collapse_quirk(ctrl, rate: float, expect: float) -> None:
    s = ctrl.init()
    sp = _rpyt(yaw_mode=N.MODE_VELOCITY, yaw_rate=rate)
    ctrl.tick(s, _inputs(), sp)  # (the very first tick sees actuatorThrust = 0 and resets yaw)
    ctrl.tick(s, _inputs(), sp)
    s[L.FS_ATTDES + 2] = 45.0  # "reference starting at 45°" (firmware-indi.md §1.2)
    for _ in range(42):  # 21 attitude updates: 45·(π/180)^21 = 5.4e-36 at 0 °/s
        ctrl.tick(s, _inputs(), sp)
    ref = ctrl.log_value(s, "ctrlINDI.n_r")
    assert ref == pytest.approx(expect, rel=0.05, abs=1e-37)
    assert abs(ref) < math.radians(1.0)  # the commanded yaw rate is effectively ignored


def test_unwrapped_yaw_error_turns_the_long_way(ctrl) -> None:
    s = ctrl.init()
    ctrl.tick(s, _inputs(att=(0, 0, -179.0)), _rpyt(yaw=179.0))
    ctrl.tick(s, _inputs(att=(0, 0, -179.0)), _rpyt(yaw=179.0))
    err = -R(179.0) - R(179.0)  # ψ_ref(NED) − ψ(NED), not wrapped: −6.25 rad instead of +0.035
    assert s[L.FS_NU + 2] == pytest.approx(24.0 * 5.0 * err, rel=1e-6)


def test_mode_selection_and_outer_loop_first_step(ctrl) -> None:
    s = ctrl.init()
    fi = _inputs(pos=(0.0, 0.0, 1.0), acc=(0.0, 0.0, 1.0))
    sp = _position(pos=(0.0, 0.0, 1.0))
    ctrl.tick(s, fi, sp)
    ctrl.tick(s, fi, sp)
    lg = ctrl.logs(s)
    # at rest, acc filter from 0: accF_z = b0·(−9.81), accFT_z = accF_z + 9.81, e_z = −accFT_z
    acc_ft = B0 * (-9.81) + 9.81
    assert lg["posCtrlIndi.accFT_z"] == pytest.approx(acc_ft, rel=1e-9)
    # G at zero attitude = [[0, −g, 0], [g, 0, 0], [0, 0, 1]] -> s̃ = e_z, T̃ = −e_z / K_thr
    assert lg["posCtrlIndi.T_tilde"] == pytest.approx(acc_ft / 0.0002473, rel=1e-6)
    assert lg["posCtrlIndi.T_incremented"] == pytest.approx(acc_ft / 0.0002473, rel=1e-6)
    assert lg["ctrlINDI.cmd_thrust"] == pytest.approx(lg["posCtrlIndi.T_incremented"])
    assert lg["ctrlINDI.n_p"] == lg["posCtrlIndi.cmd_phi"]
    # x error north: nose down (θ̃ = −e_x/g); ENU y error (left) = NED −y: roll left (φ̃ < 0)
    s = ctrl.init()
    for _ in range(2):
        ctrl.tick(s, fi, _position(pos=(0.5, 0.3, 1.0)))
    lg = ctrl.logs(s)
    assert lg["posCtrlIndi.velRef_x"] == pytest.approx(0.5) and lg["posCtrlIndi.velRef_y"] == pytest.approx(-0.3)
    assert lg["posCtrlIndi.accRef_x"] == pytest.approx(2.5)
    assert lg["posCtrlIndi.theta_tilde"] == pytest.approx(-2.5 / 9.81, rel=1e-6)
    assert lg["posCtrlIndi.phi_tilde"] == pytest.approx(-1.5 / 9.81, rel=1e-6)
    assert lg["posCtrlIndi.cmd_theta"] == pytest.approx(-R(10.0))  # pq_clamping
    assert lg["posCtrlIndi.cmd_phi"] == pytest.approx(-1.5 / 9.81, rel=1e-6)
    # roll axis in manual mode while x stays with the outer loop
    sp2 = _position(pos=(0.5, 0.3, 1.0))
    sp2[L.FSP_MODE + 1] = N.MODE_DISABLE  # mode.y disabled -> pitch from the setpoint
    sp2[L.FSP_ATT + 1] = 3.0
    ctrl.tick(s, fi, sp2)
    ctrl.tick(s, fi, sp2)
    assert ctrl.log_value(s, "ctrlINDI.n_q") == pytest.approx(R(3.0))
    assert ctrl.log_value(s, "ctrlINDI.n_p") == ctrl.log_value(s, "posCtrlIndi.cmd_phi")


def test_thrust_clamp_and_no_reset_of_outer_state(ctrl) -> None:
    s = ctrl.init()
    fi = _inputs(pos=(0.0, 0.0, 0.0), acc=(0.0, 0.0, 1.0))  # on the ground, target 5 m up
    for _ in range(4000):
        ctrl.tick(s, fi, _position(pos=(0.0, 0.0, 5.0)))
    assert ctrl.log_value(s, "posCtrlIndi.T_incremented") == 60000.0
    t_inner = ctrl.log_value(s, "posCtrlIndi.T_inner")
    ctrl.reinit(s)  # controllerINDIInit does not reset T_inner / T_incremented
    assert ctrl.log_value(s, "posCtrlIndi.T_inner") == t_inner


def test_outer_loop_inactive_uses_pid_degrees(ctrl) -> None:
    ctrl.params.set("ctrlINDI.outerLoopActive", 0)
    s = ctrl.init()
    fi = _inputs(pos=(0.0, 0.0, 1.0))
    for _ in range(10):
        ctrl.tick(s, fi, _position(pos=(0.2, 0.0, 1.0)))
    # the PID position loop writes pitch in DEGREES that INDI reads as radians (§6.3 bug)
    pitch_ref = ctrl.log_value(s, "ctrlINDI.n_q")
    # pidX: v_sp = 2·0.2 = 0.4 m/s; pidVX: 25·0.4 + 1·(0.4·0.01) -> pitch = −10.004 "rad"
    assert pitch_ref == pytest.approx(-(25.0 * 0.4 + 1.0 * 0.4 * 0.01), rel=1e-6)
    assert ctrl.control(s)[0] > 20000  # thrust from the PID (thrustBase + ...)


def test_batch_equals_loop(ctrl) -> None:
    rng = np.random.default_rng(3)
    fi = np.stack([_inputs(att=rng.normal(size=3) * 5, gyro=rng.normal(size=3) * 20,
                           pos=rng.normal(size=3)) for _ in range(5)])
    sp = np.stack([_position(pos=rng.normal(size=3)) for _ in range(5)])
    S = ctrl.init((5,))
    for _ in range(9):
        ctrl.tick(S, fi, sp)
    for k in range(5):
        s = ctrl.init()
        for _ in range(9):
            ctrl.tick(s, fi[k], sp[k])
        np.testing.assert_array_equal(S[k], s)
