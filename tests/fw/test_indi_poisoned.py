"""Poisoned INDI parameters behave as the firmware's float32 code: inf/NaN, never an exception.

Firmware (controller_indi.c): du = (ν − Ω̇_f)/g1 with g1 = 0 is ±inf, and clamp() maps it to
±bound_ctrl_input; a NaN passes clamp() and becomes 0 at the Cortex-M4's float -> int
conversion. filt_cutoff = 0 gives τ = inf, K = tan(0) = 0: a filter with zero input gain.
"""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.fw import indi_layout as L
from cfindi.fw import power
from cfindi.fw.indi import FirmwareINDI
from tests.fw.test_indi_fw import _inputs, _rpyt


def test_g1_p_zero_saturates_roll_command_instead_of_raising() -> None:
    ctrl = FirmwareINDI()
    s = ctrl.init()
    ctrl.params.set("ctrlINDI.g1_p", 0.0)
    fi = _inputs(gyro=(50.0, 0.0, 0.0))  # rolling right: ν_p < 0 -> du_p = -inf
    for _ in range(2):
        ctrl.tick(s, fi, _rpyt(thrust=30000.0))
    assert s[L.FS_DU] == -np.inf
    assert s[L.FS_UIN] == -32000.0  # clamp(-inf) = -bound_ctrl_input
    assert ctrl.control(s)[1] == -32000.0
    assert np.all(np.isfinite(ctrl.pwm(s).astype(float)))
    # the vehicle upsets: a full differential between the left and right motors
    m = ctrl.pwm(s).astype(float)
    assert abs((m[0] + m[1]) - (m[2] + m[3])) > 20000.0


def test_g1_r_plus_g2_zero_and_nan_become_zero_at_int_conversion() -> None:
    ctrl = FirmwareINDI()
    s = ctrl.init()
    ctrl.params.set("ctrlINDI.g1_r", 0.0)
    ctrl.params.set("ctrlINDI.g2", 0.0)
    ctrl.params.set("ctrlINDI.g1_q", 0.0)
    fi = _inputs()  # at rest, noise-free: ν_q − Ω̇_q = 0 -> 0/0 = NaN on the pitch axis
    for _ in range(2):
        ctrl.tick(s, fi, _rpyt(thrust=30000.0))
    assert np.isnan(s[L.FS_UIN + 1]) and np.isnan(s[L.FS_UIN + 2])
    assert ctrl.control(s)[2:].tolist() == [0.0, 0.0]  # VCVT: NaN -> 0
    assert np.all(ctrl.motor_req(s) > 0)


def test_filt_cutoff_zero_gives_a_dead_filter_not_an_exception() -> None:
    ctrl = FirmwareINDI()
    ctrl.params.set("ctrlINDI.filt_cutoff", 0.0)
    s = ctrl.init()
    b0, b1, b2, a1, a2 = s[L.FS_COEF_PQ:L.FS_COEF_PQ + 5]
    assert (b0, b1, b2, a1, a2) == (0.0, 0.0, 0.0, -2.0, 1.0)
    for _ in range(4):
        ctrl.tick(s, _inputs(gyro=(30.0, 0.0, 0.0)), _rpyt(thrust=30000.0))
    # zero input gain: the filtered roll rate and its derivative stay 0 while the gyro reads 30°/s
    assert np.all(s[L.FS_RATE_H + 2:L.FS_RATE_H + 4] == 0.0)  # filter outputs (inputs kept)
    assert s[L.FS_RATED] == 0.0
    assert np.isfinite(s[L.FS_UIN]) and s[L.FS_UIN] != 0.0  # ν acts undamped by Ω̇_f


@pytest.mark.parametrize("x, expect", [(np.nan, 0.0), (np.inf, 32767.0), (-1e9, -32768.0),
                                       (-3.7, -3.0)])
def test_trunc_int16_as_the_cortex_m4(x: float, expect: float) -> None:
    assert power.trunc_int16(x) == expect


@pytest.mark.parametrize("bad", [{"ctrlINDI.g1_p": 0.0}, {"ctrlINDI.g1_r": 0.0},
                                 {"ctrlINDI.filt_cutoff": 0.0}, {"ctrlINDI.filt_cutoff_r": 0.0}])
def test_params_upload_still_refuses_the_poisoned_values(bad) -> None:
    """The mock emulates what the firmware does with them; the ground station never sends them."""
    from cfindi.errors import ConfigError
    from cfindi.params.indi_set import param_set_from_dict, validate

    with pytest.raises(ConfigError, match="unsafe"):
        validate(param_set_from_dict(bad))
