"""Issue 11: identification on real-shaped logs (500 Hz, PWM only, dropped records, battery
sag, RPM deck), end to end through firmware-format micro-SD files and the CLI."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cfindi.cli.main import main
from cfindi.fw.power import power_chain
from cfindi.ident.coverage import coverage_study
from cfindi.ident.motors import invert_battery_comp, invert_mixer
from cfindi.ident.paramfile import read_params
from cfindi.ident.synthlog import USD_TYPES, SynthTruth, real_shaped_log
from cfindi.logs import write_usdlog

STAND = Path(__file__).resolve().parents[1] / "data" / "thrust-stand"


def write_usd(log, path: Path) -> Path:
    names = list(log.columns)
    X = np.column_stack([log[n] for n in names])
    return write_usdlog(path, {"fixedFrequency": ([(n, USD_TYPES[n]) for n in names],
                                                  log.time, X)})


@pytest.fixture(scope="module")
def usd(tmp_path_factory):
    log, truth = real_shaped_log(3)
    return write_usd(log, tmp_path_factory.mktemp("rs") / "flight.bin"), truth


def test_power_chain_inverts_to_the_commands():
    rng = np.random.default_rng(0)
    T = rng.uniform(25000, 45000, 200)
    r, p, y = (rng.uniform(-3000, 3000, 200) for _ in range(3))
    v = rng.uniform(3.2, 4.1, 200)
    _, pwm = power_chain(T, r, p, y, v)
    c = invert_mixer(invert_battery_comp(pwm.astype(float), v[:, None]))
    # PWM is an integer ratio: one PWM unit is < 1 command unit here; roll/pitch are halved
    # and truncated by the mixer (±2 units)
    assert np.max(np.abs(c[:, 0] - T)) < 3.0
    assert np.max(np.abs(c[:, 1] - r)) < 4.0 and np.max(np.abs(c[:, 2] - p)) < 4.0
    assert np.max(np.abs(c[:, 3] - y)) < 3.0


def test_usd_log_default_options_reach_accuracy_and_report_gaps(usd, capsys, tmp_path):
    path, tr = usd
    pf = tmp_path / "p.toml"
    assert main(["estimate", "actuator", str(path), "--json", "--params-out", str(pf)]) == 0
    a = json.loads(capsys.readouterr().out)
    assert a["tau_fit_s"] == pytest.approx(tr["tau"], rel=0.03)
    assert a["gaps"]["n_gaps"] >= 1
    assert main(["estimate", "effectiveness", str(path), "--json", "--no-plots",
                 "--params-out", str(pf)]) == 0
    e = json.loads(capsys.readouterr().out)
    assert e["gaps"]["n_gaps"] == a["gaps"]["n_gaps"] and e["gaps"]["missing_periods"] >= 5
    assert e["inputs"]["pwm_columns"][0] == "pwm.m1_pwm"
    for k in ("ctrlINDI.g1_p", "ctrlINDI.g1_q", "ctrlINDI.g1_r"):
        assert e["firmware"][k]["value"] == pytest.approx(tr[k], rel=0.05)
    assert e["firmware"]["ctrlINDI.g2"]["value"] == pytest.approx(tr["ctrlINDI.g2"], rel=0.2)
    assert "bootstrap" in e["method"]
    assert main(["estimate", "thrust-map", str(path), "--json", "--no-plots"]) == 0
    k = json.loads(capsys.readouterr().out)
    assert k["K_cmd"] == pytest.approx(tr["K_cmd"], rel=0.03)
    pm = k["pwm_maps"]
    assert pm["hover_pwm"][pm["chosen"]] == pytest.approx(pm["hover_pwm_measured"], rel=0.03)
    assert set(read_params(pf)) >= {"ctrlINDI.g1_p", "ctrlINDI.g2", "ctrlINDI.act_dyn_p"}


def test_sign_implausible_g2_is_warned_and_never_written(tmp_path, capsys):
    log, _ = real_shaped_log(5, duration=20.0, truth=SynthTruth(g2_si=-2.9e-5))
    path = write_usd(log, tmp_path / "neg.bin")
    pf = tmp_path / "p.toml"
    assert main(["estimate", "effectiveness", str(path), "--json", "--no-plots",
                 "--params-out", str(pf)]) == 0
    e = json.loads(capsys.readouterr().out)
    assert e["unidentifiable"] == ["ctrlINDI.g2"]
    assert any("G2" in w and "sign-implausible" in w for w in e["warnings"])
    p = read_params(pf)
    assert "ctrlINDI.g2" not in p and "ctrlINDI.g1_p" in p


def test_faulty_channels_are_detected_not_fitted(tmp_path, capsys):
    from cfindi.ident.rpm import estimate_tau_rpm

    log, tr = real_shaped_log(6, duration=20.0, faults=("rpm_fraction", "early_hole"))
    r = estimate_tau_rpm(log)
    assert set(r.faulty) == {"rpm.m3"} and r.tau == pytest.approx(tr["tau"], rel=0.03)
    assert "rpm.m3" not in r.per_motor and any("rpm.m3" in w for w in r.warnings)
    log, tr = real_shaped_log(6, duration=20.0, faults=("rpm_fraction", "vbat_stuck",
                                                        "early_hole"))
    path = write_usd(log, tmp_path / "faulty.bin")
    assert main(["log", "info", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d["channel_faults"]) == {"pm.vbatMV", "rpm.m3"}
    assert d["gaps"]["longest_gap_s"] == pytest.approx(0.06, abs=0.004)   # the early hole


def test_log_info_text_and_event_choice(usd, capsys, tmp_path):
    path, _ = usd
    assert main(["log", "info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "fixedFrequency" in out and "500 Hz" in out and "3.600 -> 3.2" in out
    assert "PWM -> RPM" in out
    assert main(["estimate", "actuator", str(path), "--event", "estPose", "--no-plots"]) == 2
    assert "choose one with --event" in capsys.readouterr().err


def _cfclient(path: Path, log, names, offset_ms: int, every: int) -> Path:
    with open(path, "w") as fh:
        fh.write("Timestamp," + ",".join(names) + "\n")
        for t, row in zip(log.time[::every], np.column_stack([log[n] for n in names])[::every]):
            fh.write(f"{int(round(t * 1000)) + offset_ms}," + ",".join(f"{v:.6g}" for v in row)
                     + "\n")
    return path


def test_cfclient_blocks_merge_from_files_and_folder(tmp_path, capsys):
    log, tr = real_shaped_log(7, duration=25.0, n_drops=(0, 0))
    d = tmp_path / "blocks"
    d.mkdir()
    _cfclient(d / "imu-20260101T10-00-00.csv", log, ["gyro.x", "gyro.y", "gyro.z", "acc.z"],
              0, 1)
    _cfclient(d / "motors-20260101T10-00-00.csv", log,
              ["pwm.m1_pwm", "pwm.m2_pwm", "pwm.m3_pwm", "pwm.m4_pwm", "pm.vbatMV"], 0, 1)
    files = sorted(str(p) for p in d.iterdir())
    for args in (files, [str(d)]):
        assert main(["estimate", "effectiveness", *args, "--json", "--no-plots",
                     "--tau", str(tr["tau"])]) == 0
        e = json.loads(capsys.readouterr().out)
        assert "densest block" in e["rate_note"] and e["rate_hz"] == pytest.approx(500.0)
        assert e["firmware"]["ctrlINDI.g1_p"]["value"] == pytest.approx(tr["ctrlINDI.g1_p"],
                                                                        rel=0.05)
    other = _cfclient(tmp_path / "late-20260101T10-00-00.csv", log, ["acc.x"], 100000, 1)
    assert main(["estimate", "effectiveness", files[0], str(other), "--no-plots"]) == 2
    assert "do not overlap in time" in capsys.readouterr().err


def test_bad_inputs_exit_2(tmp_path, capsys, usd):
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    assert main(["estimate", "thrust-map", str(empty)]) == 2
    assert "empty file" in capsys.readouterr().err
    path, _ = usd
    cut = tmp_path / "cut.bin"
    cut.write_bytes(path.read_bytes()[:-1000])
    assert main(["estimate", "actuator", str(cut), "--no-plots"]) == 2
    assert "--allow-truncated" in capsys.readouterr().err
    assert main(["estimate", "actuator", str(cut), "--no-plots", "--allow-truncated"]) == 0
    capsys.readouterr()
    noin = tmp_path / "noin.csv"
    noin.write_text("time,gyro.x,gyro.y,gyro.z\n0,1,2,3\n0.002,1,2,3\n0.004,1,2,3\n")
    assert main(["estimate", "effectiveness", str(noin), "--no-plots"]) == 2
    assert "command" in capsys.readouterr().err
    assert main(["log", "info", str(tmp_path / "missing.bin")]) == 2


def test_thrust_stand_maps_meet_the_acceptance(capsys):
    assert main(["estimate", "thrust-map", str(STAND / "cf2.1-stock-prop.csv"), "--json"]) == 0
    a = json.loads(capsys.readouterr().out)
    assert a["chosen"] == "voltage" and a["models"]["voltage"]["rms_rel_error"] < 0.05
    assert a["models"]["linear"]["rms_rel_error"] > 0.12          # reported beside it
    hover = a["hover_pwm"]["by_vbat"]["3.3"]["voltage"]
    assert 40000 < hover < 60000
    assert main(["estimate", "thrust-map", str(STAND / "cf21_stock2.csv"), "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    best = b["models"][b["chosen"]]["rms_rel_error"]
    assert best <= b["repeat_spread_rms_rel"]
    assert b["models"]["linear"]["rms_rel_error"] > best


def test_coverage_reduced():
    """CI-sized coverage check (the full ≥ 50-log study: python -m cfindi.ident.coverage 50,
    docs/identification.md). 20 logs of 20 s: each interval contains the truth in ≥ 16 (a true
    95 % interval misses ≥ 5 of 20 with probability 1.6 %) and not in all 20 for every
    parameter at once (intervals far too wide would)."""
    res = coverage_study(20, duration=20.0, bootstrap=100)
    keys = ("ctrlINDI.g1_p", "ctrlINDI.g1_q", "ctrlINDI.g1_r", "G2_si", "tau")
    for k in keys:
        assert res["hits"][k] >= 16, res
    assert sum(res["hits"][k] for k in keys) < 20 * len(keys), res
    assert max(res["median_err_over_halfwidth"].values()) > 0.2, res


def test_several_flights_combined_and_disagreement_flagged(tmp_path, capsys):
    a, tr = real_shaped_log(21, duration=20.0)
    b, _ = real_shaped_log(22, duration=20.0)
    c, _ = real_shaped_log(23, duration=20.0, truth=SynthTruth(g1=(0.0072, 0.0070, 0.0009)))
    fa, fb, fc = (write_usd(lg, tmp_path / f"{n}.bin") for lg, n in ((a, "a"), (b, "b"),
                                                                       (c, "c")))
    pf = tmp_path / "p.toml"
    assert main(["estimate", "effectiveness", str(fa), str(fb), "--json", "--params-out",
                 str(pf)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert len(d["flights"]) == 2 and d["unidentifiable"] == []
    assert d["combined"]["ctrlINDI.g1_p"]["value"] == pytest.approx(tr["ctrlINDI.g1_p"],
                                                                    rel=0.03)
    assert main(["estimate", "effectiveness", str(fa), str(fc), "--json", "--params-out",
                 str(pf)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert "ctrlINDI.g1_r" in d["unidentifiable"] and "ctrlINDI.g1_p" not in d["unidentifiable"]
    assert any("ctrlINDI.g1_r: the flights disagree" in w for w in d["warnings"])


def test_unidentifiable_removes_an_older_value_and_stand_map_is_written(tmp_path, capsys):
    from cfindi.ident.paramfile import load, write_params

    pf = tmp_path / "p.toml"
    write_params(pf, {"ctrlINDI.g2": 0.0145, "ctrlINDI.g1_p": 0.007}, estimator="earlier")
    log, _ = real_shaped_log(5, duration=20.0, truth=SynthTruth(g2_si=-2.9e-5))
    path = write_usd(log, tmp_path / "neg.bin")
    assert main(["estimate", "effectiveness", str(path), "--no-plots", "--params-out",
                 str(pf)]) == 0
    capsys.readouterr()
    d = load(pf)
    assert "ctrlINDI.g2" not in d["params"] and d["meta"]["removed_unidentifiable"] == \
        ["ctrlINDI.g2"]
    assert main(["estimate", "thrust-map", str(STAND / "cf2.1-stock-prop.csv"),
                 "--params-out", str(pf)]) == 0
    capsys.readouterr()
    d = load(pf)
    assert d["thrust_map"]["model"] == "voltage" and len(d["thrust_map"]["coef"]) == 4
    assert "ctrlINDI.g1_p" in d["params"]
