"""Reference generator (ramps, steps, excitations) and the K_cmd thrust mapping."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.errors import ConfigError
from cfindi.offboard.reference import ReferenceTrack
from cfindi.offboard.thrust import RPYT_MAX, ThrustMap, default_thrust_map, load_thrust_map


def test_ramp_then_step_then_doublet():
    r = ReferenceTrack((0.0, 0.0, 0.0))
    r.ramp_to((0.0, 0.0, -0.5), 2.0, now=10.0)
    assert r.at(11.0)[0][2] == pytest.approx(-0.25)
    assert r.at(13.0)[0][2] == pytest.approx(-0.5)
    r.step_to((0.5, 0.0, -0.5), now=13.0)
    assert r.at(13.0)[0][0] == 0.5 and list(r.target()) == [0.5, 0.0, -0.5]
    r.excite(0, "doublet", 0.2, 4.0, now=20.0)
    xs = [r.at(20.0 + t)[0][0] for t in (0.5, 1.5, 2.5, 4.5)]
    assert xs == pytest.approx([0.7, 0.3, 0.5, 0.5])


def test_chirp_stays_within_amplitude_and_ends():
    r = ReferenceTrack((0.0, 0.0, -0.5))
    r.excite(2, "chirp", 0.1, 8.0, now=0.0, f0=0.2, f1=2.0)
    z = np.array([r.at(t)[0][2] for t in np.arange(0, 9, 0.01)])
    assert np.max(np.abs(z + 0.5)) <= 0.1 + 1e-12
    assert z[-1] == -0.5


def test_default_thrust_map_hovers_the_cf21_near_the_firmware_hover_command():
    tm = default_thrust_map("cf21")
    cmd = tm.to_cmd(0.029 * 9.81)
    # firmware K_thr = 2.473e-4 m/s^2/unit -> hover at g/K_thr = 39.7k; compensation model: 38.8k
    assert 37000 < cmd < 41000
    assert tm.to_cmd(0.0) == 0 and tm.to_cmd(10.0) == RPYT_MAX and tm.to_cmd(float("nan")) == 0


def test_identification_k_cmd_file(tmp_path):
    from cfindi.ident.paramfile import write_params

    p = write_params(tmp_path / "i.toml", {"ctrlINDI.g1_p": 0.007},
                     not_uploadable={"K_cmd": 2.5e-4, "K_thr_firmware": 2.473e-4},
                     ci95={"K_cmd": 1e-6})
    tm = load_thrust_map(p, mass=0.03)
    assert tm.k_cmd == pytest.approx(2.5e-4 * 0.03) and "K_cmd" in tm.source
    bad = tmp_path / "b.toml"
    bad.write_text("[x]\nK_cmd = 7.3e-6\n")  # N/unit by mistake: not m/s^2/unit
    with pytest.raises(ConfigError, match="plausible"):
        load_thrust_map(bad, mass=0.03)
    with pytest.raises(ConfigError):
        ThrustMap(float("nan"), "x")


def test_a_ramp_faster_than_speed_max_is_stretched_and_a_step_stays_a_step():
    r = ReferenceTrack((0.0, 0.0, -0.5), speed_max=1.0)
    # 1.2 m in 0.4 s asked (3 m/s): the reference takes 1.2 s instead
    assert r.ramp_to((1.2, 0.0, -0.5), 0.4, now=0.0) == pytest.approx(1.2)
    ts = np.arange(0.0, 1.5, 0.01)
    x = np.array([r.at(t)[0][0] for t in ts])
    assert np.max(np.diff(x) / 0.01) == pytest.approx(1.0, rel=1e-9)
    assert r.at(1.2)[0][0] == pytest.approx(1.2) and r.at(0.6)[0][0] == pytest.approx(0.6)
    # a ramp already slower than speed_max is unchanged; a step is still a jump
    assert r.ramp_to((1.2, 0.5, -0.5), 2.0, now=2.0) == 2.0
    assert r.at(3.0)[0][1] == pytest.approx(0.25)
    assert r.ramp_to((0.0, 0.0, -0.5), 0.0, now=5.0) == 0.0 and r.at(5.0)[0][0] == 0.0
    with pytest.raises(ValueError, match="speed_max"):
        ReferenceTrack(speed_max=0.0)
    with pytest.raises(ValueError, match="speed_max"):
        ReferenceTrack(speed_max=float("nan"))
