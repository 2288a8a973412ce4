"""The firmware-form INDI (cfindi.fw) flying the cf21 plant through simulate() and the scenarios."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.fw import names as N
from cfindi.fw.sim_names import SIGNAL_ALIASES
from cfindi.params import load_vehicle
from cfindi.sim import ExitStatus
from cfindi.sim.metrics import step_metrics
from cfindi.sim.report import disturbance_metrics
from cfindi.sim.scenarios import run_scenario


@pytest.fixture(scope="module")
def cf():
    return load_vehicle("cf21")


def test_aliases_are_firmware_log_names():
    names = {v.name for v in N.INDI_LOGS}
    for alias in SIGNAL_ALIASES.values():
        assert alias in names


def test_firmware_step_and_hover(cf):
    run = run_scenario("steps", cf, "firmware", duration=7.5)
    res = run.result
    assert res.overall_status == ExitStatus.COMPLETE
    assert res.info["u_unit"].startswith("PWM") and res.info["controller_rate_hz"] == 1000.0
    m = step_metrics(res.t, res.pos[:, 0], 1.0, 0.0, 1.0, t_end=7.0)
    assert m["overshoot_pct"] <= 5.0
    assert m["settling_time_2pct_s"] is not None and m["settling_time_2pct_s"] < 5.0
    # the firmware clamps the tilt command at pq_clamping = 10 deg
    assert np.degrees(res.tilt.max()) < 12.0
    assert np.abs(res.pos[:, 2] + 1.0).max() < 0.05


def test_firmware_rejects_five_grams(cf):
    run = run_scenario("disturbance", cf, "firmware", duration=8.0, seed=5)
    d = disturbance_metrics(run)
    assert run.result.overall_status == ExitStatus.COMPLETE
    assert d["acc_recovery_attach_s"] is not None and d["acc_recovery_attach_s"] < 0.5
    assert d["acc_recovery_remove_s"] is not None and d["acc_recovery_remove_s"] < 0.5
    assert d["max_altitude_deviation_m"] < 0.1


def test_firmware_needs_a_motor_map():
    from cfindi.errors import ConfigError

    with pytest.raises(ConfigError, match="motor_map"):
        run_scenario("hover", load_vehicle("thesis"), "firmware", duration=0.5)
