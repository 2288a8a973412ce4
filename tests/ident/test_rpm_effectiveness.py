"""Issue 11: G1/G2 from measured rotor speed (RPM deck), on synthetic real-shaped logs."""
from __future__ import annotations

import json

import numpy as np
import pytest

from cfindi.cli.main import main
from cfindi.errors import EstimationError
from cfindi.fw import ident_names as FN
from cfindi.ident.coverage import coverage_study
from cfindi.ident.ls import iv_hac, ols_hac
from cfindi.ident.rpm_effectiveness import estimate_effectiveness_rpm
from cfindi.ident.synthlog import SENSOR_LPF_HZ, real_shaped_log
from cfindi.ident.uncertainty import block_bootstrap
from tests.ident.test_real_shaped import write_usd


def _errors(res, truth) -> dict[str, float]:
    fw = res.to_dict()["firmware"]
    return {k: fw[k]["value"] / truth[k] - 1.0 for k in (*FN.G1, FN.G2)}


@pytest.mark.parametrize("seed", [3, 7, 11])
def test_synthetic_logs_within_the_limits(seed):
    """G1 within 5 %, G2 within 8 % (regression: G2 was +12-15 % on these seeds while the
    measured rotor state went through the actuator model's one-sample step, a 2 ms delay
    worth G1_r·2 ms ≈ 0.12·G2)."""
    log, truth = real_shaped_log(seed)
    res = estimate_effectiveness_rpm(log, gyro_lpf_hz=SENSOR_LPF_HZ[0])
    err = _errors(res, truth)
    assert all(abs(err[k]) < 0.05 for k in FN.G1), err
    assert abs(err[FN.G2]) < 0.08, err
    assert not res.unidentifiable
    assert "block bootstrap of the IV fit" in res.ci_method and "τ redrawn" in res.ci_method
    for a in res.axes:                      # the bootstrap never narrows the Newey-West interval
        assert a.g1_ci95 >= a.hac_ci95 > 0


def test_rpm_coverage_reduced():
    """CI-sized coverage check of the rotor-speed method (the full 50-log study: python -m
    cfindi.ident.coverage 50 rpm, docs/identification.md): as test_coverage_reduced, 20 logs
    of 20 s, each 95 % interval contains the truth in >= 16 and not all in all 20."""
    res = coverage_study(20, duration=20.0, bootstrap=100, method="rpm")
    keys = (*FN.G1, "G2_si")
    for k in keys:
        assert res["hits"][k] >= 16, res
    assert sum(res["hits"][k] for k in keys) < 20 * len(keys), res
    assert max(res["median_err_over_halfwidth"][k] for k in keys) > 0.2, res
    assert abs(res["mean_error"]["G2_si"]) < 0.05, res       # no G2 bias left


def test_iv_block_bootstrap_covers_the_slope():
    """block_bootstrap with instruments: centred on the IV estimate, not the attenuated OLS
    one, and its spread is that of IV fits on independent data."""
    rng = np.random.default_rng(1)

    def data(r):
        x = np.convolve(r.normal(size=6000), np.ones(20) / 20, "same")
        e = np.convolve(r.normal(size=x.size), np.ones(30) / 30, "same") * 0.05   # coloured
        return (x + 0.7 * x.std() * r.normal(size=x.size))[:, None], \
            (x + 0.02 * r.normal(size=x.size))[:, None], 2.0 * x + e

    xm, z, y = data(rng)
    blocks = np.arange(xm.shape[0]) // 300
    bs = block_bootstrap([xm], y, blocks, n_boot=300, seed=0, instruments=[z])
    assert np.median(bs.draws[:, 0]) == pytest.approx(2.0, rel=0.03)
    indep = [iv_hac(*data(np.random.default_rng(s)), 10).theta[0] for s in range(2, 32)]
    assert 0.5 < bs.se[0] / np.std(indep, ddof=1) < 2.0
    g = block_bootstrap([xm, xm], y, blocks, n_boot=50, seed=0, instruments=[z, z],
                        gains=np.array([2.0, 2.0]))
    assert np.median(g.draws[:, 0]) == pytest.approx(4.0, rel=0.03)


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


@pytest.mark.parametrize("tau", [0.0, -0.05, float("nan")])
def test_a_non_positive_tau_is_refused(tau):
    """τ = 0 means "no actuator model" inside the feature code: a user's τ must be > 0."""
    from cfindi.ident.effectiveness import estimate_effectiveness

    log, _ = real_shaped_log(3, duration=10.0)
    for fn in (estimate_effectiveness, estimate_effectiveness_rpm):
        with pytest.raises(EstimationError, match="must be > 0"):
            fn(log, tau=tau)


def test_cli_method_rpm_with_several_flights(tmp_path, capsys):
    """Regression: with two files `--method rpm` was silently ignored (the PWM path ran)."""
    made = [real_shaped_log(s, duration=20.0) for s in (7, 8)]
    paths = [write_usd(lg, tmp_path / f"{i}.bin") for i, (lg, _) in enumerate(made)]
    truth = made[0][1]
    assert main(["estimate", "effectiveness", *map(str, paths), "--method", "rpm", "--json",
                 "--no-plots"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert len(d["flights"]) == 2
    for f in d["flights"].values():
        assert "measured rotor speed" in f["inputs"]["method"] and "IV" in f["method"]
    assert d["combined"][FN.G2]["value"] == pytest.approx(truth[FN.G2], rel=0.1)


def test_faulty_rpm_channel_is_refused():
    log, _ = real_shaped_log(3, duration=20.0, faults=("rpm_fraction",))
    with pytest.raises(EstimationError, match="faulty"):
        estimate_effectiveness_rpm(log)


def test_a_short_log_falls_back_to_half_second_blocks_then_to_newey_west_and_says_so():
    from cfindi.ident.effectiveness import estimate_effectiveness

    short, _ = real_shaped_log(5, duration=7.0)               # ≈ 6 one-second blocks
    tiny, _ = real_shaped_log(5, duration=4.5, n_drops=(0, 0))   # 3.5 s: 7 half-second blocks
    for fn in (estimate_effectiveness, estimate_effectiveness_rpm):
        r = fn(short, tau=0.08, tau_ci95=0.001, gyro_lpf_hz=80.0)
        assert "0.5 s blocks" in r.ci_method, r.ci_method
        assert any(w.startswith("short log") for w in r.warnings), r.warnings
        r = fn(tiny, tau=0.08, tau_ci95=0.001, gyro_lpf_hz=80.0)
        assert "Newey-West" in r.ci_method and "bootstrap" not in r.ci_method
        assert any("Newey-West only" in w and "needs 8" in w for w in r.warnings), r.warnings
    long, _ = real_shaped_log(5, duration=20.0)
    r = estimate_effectiveness_rpm(long, tau=0.08, tau_ci95=0.001, gyro_lpf_hz=80.0)
    assert "1 s blocks" in r.ci_method
    assert not any("Newey-West only" in w or w.startswith("short log") for w in r.warnings)
