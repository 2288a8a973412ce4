"""Issue 11 item 3: the chosen non-linear thrust map ([thrust_map] of `estimate thrust-map
STAND.csv --params-out`) drives the offboard thrust command and is reported, never uploaded."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cfindi.cli.main import main
from cfindi.errors import ConfigError
from cfindi.fw.power import battery_compensate
from cfindi.ident import paramfile
from cfindi.ident.thrust_models import fit_thrust_models, read_thrust_stand
from cfindi.offboard.thrust import ThrustMap, load_thrust_map
from cfindi.offboard.thrust_pwm import PwmThrustMap, pwm_thrust_map
from cfindi.params.indi_set import load_param_set

STAND = Path(__file__).resolve().parents[1] / "data" / "thrust-stand" / "cf2.1-stock-prop.csv"
#: a mass the stand map hovers below the RPYT cap of 60000 at 3.4-3.6 V (the stand's voltage map
#: needs more PWM at *higher* voltage: its vbat column falls with the load, see the docs)
MASS = 0.025


@pytest.fixture(scope="module")
def stand_file(tmp_path_factory):
    """The CLI's --params-out of the stand fit, with one uploadable parameter beside it."""
    pf = tmp_path_factory.mktemp("tm") / "ident.toml"
    paramfile.write_params(pf, {"ctrlINDI.g1_p": 0.0070}, estimator="earlier")
    assert main(["estimate", "thrust-map", str(STAND), "--params-out", str(pf), "--json",
                 "--mass", str(MASS), "--vbat", "3.6"]) == 0
    return pf


def _hover_pwm_of_command(cmd: int, vbat: float) -> float:
    """PWM the firmware's battery compensation makes of a collective command at hover (every
    motor gets the collective command through the legacy mixer)."""
    return float(np.asarray(battery_compensate(float(cmd), vbat)))


def test_hover_command_from_the_chosen_map_gives_its_hover_pwm(stand_file):
    tm = load_thrust_map(stand_file, MASS, vbat=3.6)
    assert isinstance(tm, PwmThrustMap) and tm.model == "voltage"
    choice = fit_thrust_models(read_thrust_stand(STAND))
    for v in (3.6, 3.5, 3.4):
        predicted = choice.best.hover_pwm(MASS, v)          # the map's prediction at V
        cmd = tm.to_cmd(MASS * 9.81, vbat=v)
        assert _hover_pwm_of_command(cmd, v) == pytest.approx(predicted, abs=3.0)
        # and the map gives m·g at that PWM
        assert tm.thrust(_hover_pwm_of_command(cmd, v), v) == pytest.approx(MASS * 9.81,
                                                                             rel=2e-3)
    # the stored voltage is used when no voltage is given
    assert tm.to_cmd(MASS * 9.81) == tm.to_cmd(MASS * 9.81, vbat=3.6)
    assert tm.at_vbat(3.4).to_cmd(MASS * 9.81) == tm.to_cmd(MASS * 9.81, vbat=3.4)


def test_quadratic_map_hover_command_and_voltage_dependence():
    choice = fit_thrust_models(read_thrust_stand(STAND))
    q = choice.models["quadratic"]
    tm = pwm_thrust_map({"model": "quadratic", "coef": [float(c) for c in q.coef]}, "t", 3.7)
    for v in (3.9, 3.6, 3.4):
        cmd = tm.to_cmd(MASS * 9.81, vbat=v)
        assert _hover_pwm_of_command(cmd, v) == pytest.approx(q.hover_pwm(MASS, v), abs=3.0)
    # a PWM-only map needs the same PWM at every voltage; the firmware raises the PWM of a
    # command as the battery sags, so the command that gives it must fall
    assert tm.to_cmd(MASS * 9.81, vbat=3.4) < tm.to_cmd(MASS * 9.81, vbat=4.0)


def test_limits_and_bad_tables():
    choice = fit_thrust_models(read_thrust_stand(STAND))
    tm = pwm_thrust_map(choice.best.to_dict() | {"coef": list(choice.best.coef)}, "t", 3.7)
    assert tm.to_cmd(0.0) == 0 and tm.to_cmd(float("nan")) == 0 and tm.to_cmd(-1.0) == 0
    assert tm.to_cmd(10.0) == 60000          # beyond full PWM: the RPYT cap
    for bad in ({"model": "cubic", "coef": [1.0]}, {"model": "quadratic", "coef": [1.0]},
                {"model": "linear", "coef": ["x"]}, {"coef": [1.0]},
                {"model": "linear", "coef": [-1.0]}):
        with pytest.raises(ConfigError):
            pwm_thrust_map(bad, "bad", 3.7)
    with pytest.raises(ConfigError, match="LiPo"):
        tm.at_vbat(12.0)


def test_file_without_table_keeps_the_linear_map(tmp_path):
    pf = tmp_path / "k.toml"
    pf.write_text("[not_uploadable]\nK_cmd = 2.5e-4\n")
    tm = load_thrust_map(pf, MASS)
    assert isinstance(tm, ThrustMap) and tm.k_cmd == pytest.approx(2.5e-4 * MASS)


def test_thrust_map_is_reported_never_uploaded(stand_file, capsys):
    assert set(load_param_set(stand_file).values) == {"ctrlINDI.g1_p"}
    capsys.readouterr()
    assert main(["params", "upload", str(stand_file), "--check", "--uri", "udp://x"]) == 0
    out = capsys.readouterr().out
    assert "1 parameters valid" in out and "thrust map" in out and "not uploaded" in out


def test_params_diff_and_show_report_the_map(stand_file, capsys):
    from cfindi.mock import MockCrazyflie

    m = MockCrazyflie(port=0, speed="realtime", seed=2)
    try:
        capsys.readouterr()
        assert main(["params", "diff", str(stand_file), "--uri", m.uri, "--vbat", "3.5"]) == 1
        out = capsys.readouterr().out
        assert "ctrlINDI.g1_p" in out and "1 of 1 parameters differ" in out
        assert "thrust map (offboard thrust mapping, not a firmware parameter, not uploaded): " \
               "voltage" in out and "3.5 V" in out
        assert main(["params", "show", "--uri", m.uri, "--group", "ctrlINDI",
                     "--thrust-map", str(stand_file)]) == 0
        out = capsys.readouterr().out
        assert "ctrlINDI.g1_p" in out and "thrust map (offboard" in out
    finally:
        m.stop()
