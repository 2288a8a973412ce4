"""Issue 11 end to end: the mock records its flight as a firmware-format micro-SD log (real
cflib over real UDP flies it), and the default CLI pipeline identifies the vehicle from it."""
from __future__ import annotations

import json

import numpy as np
import pytest

from cfindi.cli.main import main
from cfindi.fw import ident_names as FN
from cfindi.fw import link_names as LN
from cfindi.ident.flight import truth_values
from cfindi.logs import read_log
from cfindi.logs.usdwriter import PRESETS, parse_config_txt
from cfindi.params import load_vehicle
from tests.mock.conftest import close, connect


SENT: list[list[float]] = []      #: external poses sent during the fixture's flight


@pytest.fixture(scope="module")
def mock_usd(tmp_path_factory):
    from cfindi.mock import MockCrazyflie

    path = tmp_path_factory.mktemp("usd") / "flight.bin"
    m = MockCrazyflie(port=0, speed="stepped", seed=4, controller=3, usdlog=str(path))
    cf = connect(m.uri)
    try:
        rng = np.random.default_rng(1)

        def stream(sp, seconds, every=0.05):
            for _ in range(int(round(seconds / every))):
                cf.commander.send_position_setpoint(*sp)
                # the motion-capture feed (20 Hz): the true pose as an external pose packet
                pose = m.read(lambda v: [v.getter(n)() for n in LN.POS + LN.QUAT])
                cf.extpos.send_extpose(*pose)
                SENT.append(pose)
                m.advance(every)

        stream((0.0, 0.0, 0.5, 0.0), 3.0)
        for _ in range(45):     # position and yaw steps: every axis excited by the onboard INDI
            stream((rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(0.35, 0.7),
                    rng.uniform(-40, 40)), 0.4)
        m.read(lambda v: v.usd.close())      # stop logging: the CRC trailer is written
    finally:
        close(cf, m)
        m.stop()
    return path


def test_mock_writes_the_deck_format(mock_usd):
    cfg = parse_config_txt((mock_usd.parent / "config.txt").read_text())
    assert cfg == PRESETS["brushed-cf21-rpm"]
    assert cfg.triggers == (("estPose", FN.LOC_SRV),)
    log = read_log(mock_usd)
    assert log.kind == "usdlog" and log.meta.extra["crc_ok"] and not log.truncated
    types = log.meta.extra["types"]
    assert types["pm.vbatMV"] == "H" and types["pwm.m1_pwm"] == "I" and types["rpm.m1"] == "H"
    assert types["gyro.x"] == "f" and list(log.columns) == list(cfg.variables)
    dt = np.diff(log.time)
    assert np.median(dt) == pytest.approx(0.002)
    assert np.any((dt > 0.011) & (dt < 0.017))      # a dropped-record run of 5-7 records
    assert not any(n.startswith(("ctrlINDI.", "controller.")) for n in log.names)


def test_mock_records_the_mocap_pose_event(mock_usd, capsys):
    """Issue 11: estPose (asynchronous, locSrv.* of every external pose packet) is written,
    decoded, shown by `log info`, and not what the estimators read by default."""
    from cfindi.logs.usdlog import read_usdlog_events

    ev = read_usdlog_events(mock_usd)
    assert ev.crc_ok and set(ev.data) == {"fixedFrequency", "estPose"}
    pose = ev.data["estPose"]
    got = np.column_stack([pose[n] for n in FN.LOC_SRV])
    sent = np.asarray(SENT, dtype=np.float32)
    # every packet of the 20 Hz feed, except those lost in dropped-record runs (5-7 records
    # of 2 ms: at most one pose per run)
    assert len(sent) - 4 <= got.shape[0] <= len(sent)
    assert np.median(np.diff(pose["timestamp"])) == pytest.approx(0.05, abs=0.002)
    assert np.all(np.isin(got[:, 2], sent[:, 2]))               # values as sent (float32)
    assert np.abs(got[:, 3:]).max() <= 1.0 and np.allclose(np.linalg.norm(got[:, 3:], axis=1), 1,
                                                             atol=1e-3)
    assert ev.types["estPose"] == {n: "f" for n in FN.LOC_SRV}
    # the pose follows the flight: z between the setpoints' 0.35 and 0.7 m after take-off
    assert 0.3 < float(np.median(got[:, 2])) < 0.75
    assert main(["log", "info", str(mock_usd)]) == 0
    out = capsys.readouterr().out
    assert "estPose (" in out and "analysed: fixedFrequency" in out
    assert "estPose: " in out and "at 20 Hz" in out and "locSrv.qw" in out
    log = read_log(mock_usd)
    assert log.meta.extra["event"] == "fixedFrequency"            # estimators read this one
    assert not any(n.startswith("locSrv.") for n in log.names)


def test_default_pipeline_identifies_the_mock(mock_usd, capsys):
    tr = truth_values(load_vehicle("cf21"))
    assert main(["estimate", "actuator", str(mock_usd), "--json"]) == 0
    a = json.loads(capsys.readouterr().out)
    # was −2.7 % while the recorder wrote rotor speeds 1 ms after the PWM acted (now +0.1 %)
    assert a["tau_fit_s"] == pytest.approx(tr["tau"], rel=0.015)
    assert a["vbat"] == "measured"
    assert main(["estimate", "effectiveness", str(mock_usd), "--json", "--no-plots"]) == 0
    e = json.loads(capsys.readouterr().out)
    assert e["gaps"]["n_gaps"] >= 1 and "80 Hz" in e["sensor_filter_note"]
    for k in ("ctrlINDI.g1_p", "ctrlINDI.g1_q", "ctrlINDI.g1_r"):
        assert e["firmware"][k]["value"] == pytest.approx(tr[k], rel=0.05)
    assert e["firmware"]["ctrlINDI.g2"]["value"] == pytest.approx(tr["ctrlINDI.g2"], rel=0.2)


def test_pwm_level_map_predicts_the_flown_hover_pwm(mock_usd, capsys):
    """Issue 11 item 3: a map at PWM level gives the hover PWM the vehicle flew at (the linear
    K_cmd's g/K_cmd is a mixer command before the battery compensation, not a PWM)."""
    assert main(["estimate", "thrust-map", str(mock_usd), "--json", "--no-plots"]) == 0
    d = json.loads(capsys.readouterr().out)["pwm_maps"]
    assert set(d["hover_pwm"]) == {"linear", "quadratic", "voltage"}
    assert d["hover_pwm"][d["chosen"]] == pytest.approx(d["hover_pwm_measured"], rel=0.03)
    assert d["cv_mse"][d["chosen"]] == min(d["cv_mse"].values())


def test_thrust_map_k_cmd_on_the_mock_flight(mock_usd, capsys):
    """Regression (issue 11): K_cmd from a mock-recorded µSD log at default options within 3 %
    of the vehicle's 4k/m. Was −15 %: the command was reconstructed with the firmware's
    ~100 ms-filtered voltage while the motors run on the cell's sagging terminal voltage, and
    the lag was put on the collective command rather than on each rotor's speed."""
    tr = truth_values(load_vehicle("cf21"))
    assert main(["estimate", "thrust-map", str(mock_usd), "--json", "--no-plots"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["K_cmd"] == pytest.approx(tr["K_cmd"], rel=0.03)
    assert d["inputs"]["vbat"] == "measured"
    assert d["r2"] > 0.95


def test_rotor_speed_identification_on_the_mock(mock_usd, capsys):
    """Issue 11: G1/G2 from the mock's RPM deck (IV fit) at default options."""
    tr = truth_values(load_vehicle("cf21"))
    assert main(["estimate", "effectiveness", str(mock_usd), "--method", "rpm", "--json",
                 "--no-plots"]) == 0
    e = json.loads(capsys.readouterr().out)
    for k in ("ctrlINDI.g1_p", "ctrlINDI.g1_q", "ctrlINDI.g1_r"):
        assert e["firmware"][k]["value"] == pytest.approx(tr[k], rel=0.05)
    # was +9.7 % while the measured rotor state went through the actuator model's 2 ms step
    assert e["firmware"]["ctrlINDI.g2"]["value"] == pytest.approx(tr["ctrlINDI.g2"], rel=0.08)
    assert not e["unidentifiable"]
    # 12.4 s in 6 segments: too few 1 s blocks; the bootstrap uses 0.5 s ones and says so
    assert "0.5 s blocks" in e["method"] and any(w.startswith("short log") for w in e["warnings"])
