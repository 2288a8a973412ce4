"""Issue 11: G1/G2 from measured rotor speed (RPM deck), on synthetic real-shaped logs."""
from __future__ import annotations

import json

import numpy as np
import pytest

from cfindi.cli.main import main
from cfindi.errors import EstimationError
from cfindi.fw import ident_names as FN
from cfindi.ident.ls import iv_hac, ols_hac
from cfindi.ident.rpm_effectiveness import estimate_effectiveness_rpm
from cfindi.ident.synthlog import SENSOR_LPF_HZ, real_shaped_log
from tests.ident.test_real_shaped import write_usd


def _errors(res, truth) -> dict[str, float]:
    fw = res.to_dict()["firmware"]
    return {k: fw[k]["value"] / truth[k] - 1.0 for k in (*FN.G1, FN.G2)}


@pytest.mark.parametrize("seed", [3, 7, 11])
def test_synthetic_logs_within_the_limits(seed):
    log, truth = real_shaped_log(seed)
    res = estimate_effectiveness_rpm(log, gyro_lpf_hz=SENSOR_LPF_HZ[0])
    err = _errors(res, truth)
    assert all(abs(err[k]) < 0.05 for k in FN.G1), err
    assert abs(err[FN.G2]) < 0.20, err
    assert not res.unidentifiable


def test_g1_does_not_follow_the_assumed_tau():
    """The PWM path's G1 scales with the assumed τ; from measured rotor speed τ only shapes
    the instruments and the unit scale."""
    log, truth = real_shaped_log(3)
    g = [estimate_effectiveness_rpm(log, tau=t, gyro_lpf_hz=80.0).to_dict()["firmware"]
         for t in (0.056, 0.08, 0.104)]                   # τ −30 %, truth, +30 %
    for k in FN.G1:
        v = np.array([d[k]["value"] for d in g])
        assert np.ptp(v) / v[1] < 0.03, (k, v)
        assert v[1] == pytest.approx(truth[k], rel=0.05)


def test_iv_removes_the_attenuation_of_a_noisy_regressor():
    rng = np.random.default_rng(0)
    x = np.convolve(rng.normal(size=5000), np.ones(20) / 20, "same")   # true regressor
    y = 2.0 * x + 0.01 * rng.normal(size=x.size)
    xm = x + 0.7 * x.std() * rng.normal(size=x.size)                   # measured with noise
    z = x + 0.02 * rng.normal(size=x.size)                            # instrument
    assert ols_hac(xm, y, 10).theta[0] < 1.6                          # attenuated (≈ 2/1.49)
    assert iv_hac(xm, z, y, 10).theta[0] == pytest.approx(2.0, rel=0.02)
    with pytest.raises(EstimationError):
        iv_hac(xm[:, None], np.column_stack([z, z]), y, 10)


def test_cli_method_rpm(tmp_path, capsys):
    log, truth = real_shaped_log(7, duration=20.0)
    path = write_usd(log, tmp_path / "f.bin")
    assert main(["estimate", "effectiveness", str(path), "--method", "rpm", "--json",
                 "--no-plots"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert "measured rotor speed" in d["inputs"]["method"] and "IV" in d["method"]
    for k in FN.G1:
        assert d["firmware"][k]["value"] == pytest.approx(truth[k], rel=0.05)
    assert d["firmware"][FN.G2]["value"] == pytest.approx(truth[FN.G2], rel=0.2)


def test_faulty_rpm_channel_is_refused():
    log, _ = real_shaped_log(3, duration=20.0, faults=("rpm_fraction",))
    with pytest.raises(EstimationError, match="faulty"):
        estimate_effectiveness_rpm(log)
