"""Estimator cores on synthetic logs of known linear models (no simulator)."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.errors import EstimationError, LogFormatError
from cfindi.ident.actuator import estimate_actuator
from cfindi.ident.effectiveness import estimate_effectiveness
from cfindi.ident.paramfile import read_params, write_params
from cfindi.ident.thrust_map import estimate_thrust_map
from cfindi.logs import FlightLog

from .synth import linear_log


@pytest.fixture(scope="module")
def log45():
    return linear_log(tau=0.045, g1=(0.006, 0.0081, 0.0012), g2=2.0e-5, k_cmd=2.3e-4, seed=4)


def test_effectiveness_recovers_non_default_truth(log45):
    r = estimate_effectiveness(log45, tau=0.045)
    for a, g in zip(r.axes, (0.006, 0.0081, 0.0012)):
        assert a.g1 == pytest.approx(g, rel=0.03)
        assert a.g1_ci95 < 0.05 * a.g1 and a.r2 > 0.6
        assert abs(a.g1 - g) < 3 * a.g1_ci95 + 0.01 * g    # interval is honest
    yaw = r.axis("r")
    assert yaw.g2_si == pytest.approx(2.0e-5, rel=0.15)
    fw = r.fw_params()
    assert fw["ctrlINDI.g2"] == pytest.approx(yaw.g2_si * 500.0)


def test_actuator_fit_and_63_rule(log45):
    r = estimate_actuator(log45)
    assert len(r.steps) >= 15
    assert r.tau_fit == pytest.approx(0.045, rel=0.03)
    assert r.tau_63 == pytest.approx(0.045, rel=0.10)
    assert r.act_dyn == pytest.approx(1 - np.exp(-0.002 / r.tau_fit))


def test_thrust_map(log45):
    r = estimate_thrust_map(log45, tau=0.045)
    assert r.k_cmd == pytest.approx(2.3e-4, rel=0.03)
    assert r.to_dict()["ratio_to_firmware"] == pytest.approx(2.3e-4 / 2.473e-4, rel=0.03)


def test_no_excitation_is_refused():
    log = linear_log(duration=6.0, seed=1)
    flat = dict(log.columns)
    flat["ctrlINDI.cmd_pitch"] = np.zeros(len(log))
    with pytest.raises(EstimationError, match="no excitation on the pitch axis"):
        estimate_effectiveness(FlightLog(log.time, flat, log.meta))
    flat = dict(log.columns)
    flat["ctrlINDI.cmd_thrust"] = np.full(len(log), 40000.0)
    with pytest.raises(EstimationError, match="clean steps"):
        estimate_actuator(FlightLog(log.time, flat, log.meta))
    with pytest.raises(EstimationError, match="no thrust excitation"):
        estimate_thrust_map(FlightLog(log.time, flat, log.meta))


def test_bad_logs_name_what_is_missing():
    log = linear_log(duration=6.0, seed=2)
    cols = {k: v for k, v in log.columns.items() if k not in ("gyro.y", "ctrlINDI.cmd_yaw")}
    with pytest.raises(LogFormatError, match=r"body-rate columns; need \(gyro\.x"):
        estimate_effectiveness(FlightLog(log.time, cols, log.meta))
    cols = dict(log.columns)
    cols["ctrlINDI.cmd_roll"] = np.full(len(log), np.nan)
    with pytest.raises(LogFormatError, match="without a single finite value: ctrlINDI.cmd_roll"):
        estimate_effectiveness(FlightLog(log.time, cols, log.meta))
    cols = dict(log.columns)
    cols["gyro.x"] = cols["gyro.x"].copy()
    cols["gyro.x"][1000] = np.inf
    with pytest.raises(LogFormatError, match="'gyro.x' holds inf"):
        estimate_effectiveness(FlightLog(log.time, cols, log.meta))
    cols = dict(log.columns)
    cols["gyro.z"] = cols["gyro.z"].copy()
    cols["gyro.z"][1000:1100] = np.nan                  # a 0.2 s hole in a 500 Hz column
    # issue 11: a hole is a gap between two segments (reported), not a refusal
    r = estimate_effectiveness(FlightLog(log.time, cols, log.meta), bootstrap=0)
    assert r.gaps["n_gaps"] == 1 and r.gaps["missing_periods"] == 100
    assert r.gaps["gaps"][0]["t0"] == pytest.approx(1.998) and r.gaps["n_segments"] == 2
    short = log.slice(0.0, 1.0)
    with pytest.raises(EstimationError, match="too short"):
        estimate_effectiveness(short)
    with pytest.raises(EstimationError, match="too short"):
        estimate_thrust_map(short)


def test_param_file_round_trip_and_merge(tmp_path):
    p = tmp_path / "ident.toml"
    write_params(p, {"ctrlINDI.act_dyn_p": 0.044}, ci95={"ctrlINDI.act_dyn_p": 0.001},
                 estimator="actuator", source="a.csv")
    write_params(p, {"ctrlINDI.g1_p": 0.0071}, not_uploadable={"K_thr": 2.5e-4},
                 estimator="effectiveness", source="b.csv")
    assert read_params(p) == {"ctrlINDI.act_dyn_p": 0.044, "ctrlINDI.g1_p": 0.0071}
    text = p.read_text()
    assert "K_thr" in text and "[not_uploadable]" in text and '"ctrlINDI.g1_p" = 0.0071' in text


def test_actuator_rejects_a_corrupted_step(log45):
    cols = dict(log45.columns)
    acc = cols["acc.z"].copy()
    k = int(np.searchsorted(log45.time, 5.0))
    acc[k:k + 200] = acc[k - 1]           # e.g. the vehicle touched something: response frozen
    cols["acc.z"] = acc
    r = estimate_actuator(FlightLog(log45.time, cols, log45.meta))
    assert r.rejected >= 1
    assert r.tau_fit == pytest.approx(0.045, rel=0.03)


def test_estimators_read_usdlog_and_cfclient_files(tmp_path):
    """The same flight through the µSD binary and cfclient CSV readers gives the same result."""
    from cfindi.logs import read_log, write_usdlog

    log = linear_log(tau=0.045, duration=8.0, seed=9)
    names = log.names
    X = np.column_stack([log[n] for n in names])
    p = write_usdlog(tmp_path / "log00", {"fixedFrequency": ([(n, "f") for n in names],
                                                             log.time + 12.0, X)})
    usd = read_log(p)
    assert usd.kind == "usdlog"
    csv = tmp_path / "ident-20260812T10-11-12.csv"
    with open(csv, "w") as fh:
        fh.write("Timestamp," + ",".join(names) + "\n")
        for t, row in zip(log.time, X):
            fh.write(f"{int(round(t * 1000)) + 5000}," + ",".join(str(v) for v in row) + "\n")
    cfc = read_log(csv)
    assert cfc.kind == "cfclient"
    ref = estimate_effectiveness(log, tau=0.045)
    for other in (usd, cfc):
        r = estimate_effectiveness(other, tau=0.045)
        for a, b in zip(r.axes, ref.axes):
            assert a.g1 == pytest.approx(b.g1, rel=2e-3)
        assert estimate_actuator(other).tau_fit == pytest.approx(0.045, rel=0.03)


def test_gaps_are_segmented_by_default(log45):
    cols = dict(log45.columns)
    for name in ("gyro.x", "ctrlINDI.cmd_thrust", "acc.z"):
        cols[name] = cols[name].copy()
        cols[name][4000:4150] = np.nan                    # 0.3 s of lost packets at t = 8 s
    holed = FlightLog(log45.time, cols, log45.meta)
    r = estimate_effectiveness(holed, tau=0.045)
    assert r.gaps["n_gaps"] == 1 and r.gaps["gap_time_s"] == pytest.approx(0.3, abs=0.01)
    assert r.axis("p").g1 == pytest.approx(0.006, rel=0.03)
    assert r.axis("p").fit.n < estimate_effectiveness(log45, tau=0.045).axis("p").fit.n - 500
    a = estimate_actuator(holed, allow_gaps=True)
    assert a.tau_fit == pytest.approx(0.045, rel=0.03)
    assert estimate_thrust_map(holed, tau=0.045, allow_gaps=True).k_cmd == pytest.approx(
        2.3e-4, rel=0.03)


def test_known_sensor_lowpass_is_compensated():
    """Real Crazyflie sensors: 80 Hz gyro and 30 Hz accelerometer 2-pole low-passes."""
    from cfindi.control.filters import butterworth2_fw_coeffs, lowpass2_filter

    log = linear_log(tau=0.0617, seed=3)
    cols = dict(log.columns)
    for names, fc in ((("gyro.x", "gyro.y", "gyro.z"), 80.0), (("acc.z",), 30.0)):
        for n in names:
            x = cols[n]
            cols[n] = lowpass2_filter(butterworth2_fw_coeffs(fc, 0.002), x - x[0]) + x[0]
    real = FlightLog(log.time, cols, log.meta)
    plain = estimate_actuator(real)
    assert plain.tau_fit > 1.15 * 0.0617                   # uncompensated: far too slow
    comp = estimate_actuator(real, acc_lpf_hz=30.0)
    assert comp.tau_fit == pytest.approx(0.0617, rel=0.03)
    assert comp.tau_63 == pytest.approx(0.0617, rel=0.10)
    ref = estimate_effectiveness(log, tau=0.0617)
    eff = estimate_effectiveness(real, tau=0.0617, gyro_lpf_hz=80.0)
    assert eff.axis("r").g2_si == pytest.approx(ref.axis("r").g2_si, rel=0.03)
    assert estimate_thrust_map(real, tau=0.0617, acc_lpf_hz=30.0).k_cmd == pytest.approx(
        2.526e-4, rel=0.01)
