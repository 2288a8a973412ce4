"""Motor-level log units (cfindi.frames, re-exported from frames/motor_units.py): known values and
round trips, and the refused thrust-command scale."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cfindi import frames as F
from cfindi.errors import ConfigError


def test_battery_millivolts_to_volts() -> None:
    np.testing.assert_allclose(F.mv_to_v([4200, 3700, 0]), [4.2, 3.7, 0.0], rtol=1e-15)


def test_rpm_deck_speeds_known_values_and_round_trip() -> None:
    # 60 rpm is one revolution per second = 2 pi rad/s; a hovering CF 2.1 rotor ~ 16000 rpm
    np.testing.assert_allclose(F.rpm_to_rad_s([60.0, 16000.0]), [2 * math.pi, 1675.516], rtol=1e-6)
    np.testing.assert_allclose(F.rad_s_to_rpm([2 * math.pi, 1000.0]), [60.0, 9549.297], rtol=1e-6)
    w = np.linspace(0.0, 2500.0, 7)
    np.testing.assert_allclose(F.rpm_to_rad_s(F.rad_s_to_rpm(w)), w, rtol=1e-12, atol=1e-12)


def test_thrust_stand_grams_force_to_newton() -> None:
    # 100 gf = 0.1 kg under standard gravity; a CF 2.1 (27 g) hovers on 0.265 N
    np.testing.assert_allclose(F.grams_force_to_newton([100.0, 27.0, 0.0]), [0.981, 0.26487, 0.0],
                               rtol=1e-12)
    assert F.grams_force_to_newton(100.0, g=9.80665) == pytest.approx(0.980665, rel=1e-12)


@pytest.mark.parametrize("bad", [0.0, -0.12, float("nan")])
def test_thrust_command_scale_must_be_positive(bad: float) -> None:
    with pytest.raises(ConfigError, match="thrust_max_per_motor"):
        F.collective_thrust_to_cmd(0.3, thrust_max_per_motor=bad)
