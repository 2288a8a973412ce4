"""The mock's µSD records line up as the firmware's do (a row's PWM beside the state its tick
started from), and the PWM -> RPM τ uses the voltage the motors are driven with (issue 11)."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.fw import ident_names as FN
from cfindi.fw import link_names as LN
from cfindi.ident.flight import truth_values
from cfindi.ident.rpm import estimate_tau_rpm
from cfindi.logs import read_log
from cfindi.params import load_vehicle
from tests.mock.conftest import close, connect


def test_rotor_speed_of_a_row_has_not_yet_seen_that_rows_pwm(tmp_path):
    """Regression: the recorder ran after the plant step, so the rotor speed of the row where
    the PWM steps from 0 had already spun up for 1 ms (the τ fit read a 1 ms shorter lag:
    mock µSD flight τ −2.7 %, now −0.4 %)."""
    from cfindi.mock import MockCrazyflie

    path = tmp_path / "step.bin"
    m = MockCrazyflie(port=0, speed="stepped", seed=2, usdlog=str(path))
    try:
        m.advance(0.1)
        if m.read(lambda v: v.k) % 2 == 0:   # the enable lands on a recording (500 Hz) step
            m.advance(0.001)
        for i in range(1, 5):
            m.set_param(f"motorPowerSet.m{i}", 40000, notify=False)
        m.set_param("motorPowerSet.enable", 1, notify=False)
        m.advance(0.05)
        m.read(lambda v: v.usd.close())
    finally:
        m.stop()
    log = read_log(path)
    pwm, rpm = log[FN.PWM[0]], log[FN.RPM[0]]
    first = int(np.argmax(pwm > 0))
    assert first > 0 and pwm[first] == 40000 and np.all(pwm[first:] == 40000)
    assert np.all(rpm[:first + 1] == 0.0)      # at rest when that row's tick began
    assert np.all(np.diff(rpm[first:first + 10]) > 0)   # then spins up, row by row


@pytest.fixture(scope="module")
def thrust_transient_flight(tmp_path_factory):
    """A cf21 mock flight with vertical steps: collective thrust changes make the cell sag
    faster than the firmware's voltage filter follows, so filtered and measured differ."""
    from cfindi.mock import MockCrazyflie

    path = tmp_path_factory.mktemp("usd_z") / "flight.bin"
    m = MockCrazyflie(port=0, speed="stepped", seed=4, controller=3, usdlog=str(path))
    cf = connect(m.uri)
    try:
        def stream(sp, seconds, every=0.05):
            for _ in range(int(round(seconds / every))):
                cf.commander.send_position_setpoint(*sp)
                cf.extpos.send_extpose(*m.read(lambda v: [v.getter(n)() for n in
                                                          LN.POS + LN.QUAT]))
                m.advance(every)

        stream((0.0, 0.0, 0.5, 0.0), 3.0)
        for k in range(20):
            stream((0.0, 0.0, 0.3 if k % 2 else 0.8, 0.0), 0.45)
        m.read(lambda v: v.usd.close())
    finally:
        close(cf, m)
        m.stop()
    return read_log(path)


def test_tau_uses_the_measured_battery_voltage_by_default(thrust_transient_flight):
    """The motors get PWM x the instantaneous voltage; inverting with the firmware's ~100 ms
    filtered voltage puts the sag's slow dynamics into the lag. On this flight: filtered τ
    +12.7 %, measured +2.9 % (the rest: the mock's 10 ms voltage-sensing lag); the measured
    one also explains the rotor speeds better (R² 0.99998 vs 0.9984)."""
    tau = truth_values(load_vehicle("cf21"))["tau"]
    r = estimate_tau_rpm(thrust_transient_flight)
    f = estimate_tau_rpm(thrust_transient_flight, vbat_filtered=True)
    assert r.tau == pytest.approx(tau, rel=0.045)
    assert f.tau / tau - 1.0 > 0.08                 # this log does tell the two apart
    assert min(r.r2.values()) > max(f.r2.values())
    assert (r.vbat, f.vbat) == ("measured", "firmware-filtered")
    assert r.to_dict()["vbat"] == "measured"
