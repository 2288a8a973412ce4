"""Vehicle parameter loading and validation."""
from __future__ import annotations

import math
from importlib import resources

import numpy as np
import pytest

from cfindi.errors import ConfigError
from cfindi.params import available_vehicles, load_vehicle, vehicle_from_table
from cfindi.params.vehicle import _read_toml


def test_available_and_sources():
    names = available_vehicles()
    assert {"thesis", "cf21"} <= set(names)
    for n in names:
        p = load_vehicle(n)
        # every number in the data file carries a source
        for key in ("mass", "inertia", "thrust_quad", "motor_tau", "drag_lin"):
            assert p.sources[key].strip()


def test_thesis_thrust_to_weight_about_two():
    p = load_vehicle("thesis")
    assert p.max_thrust() / (p.mass * p.gravity) == pytest.approx(2.0, rel=1e-3)
    assert p.motor_tau == pytest.approx(0.061658)


def test_cf21_consistent_with_firmware_compensation():
    p = load_vehicle("cf21")
    # hover at ~39k command: each motor carries m g / 4 = c/65535 * 0.12 N
    c_hover = p.mass * p.gravity / 4 / 0.12 * 65535
    assert 37000 < c_hover < 40500
    assert p.lever_x == pytest.approx(0.046 / math.sqrt(2), rel=1e-5)
    assert p.motor_map is not None and p.motor_map.cmd_thrust_max == 0.12


def _table(**over):
    t = dict(_read_toml(None)["cf21"])
    t.update(over)
    return t


@pytest.mark.parametrize("key,value,msg", [
    ("mass", {"value": float("nan"), "source": "x"}, "not finite"),
    ("mass", {"value": -0.01, "source": "x"}, ">= 0"),
    ("motor_tau", {"value": 0.0, "source": "x"}, "> 0"),
    ("mass", {"value": 0.029, "source": ""}, "no 'source'"),
    ("omega_max", {"value": 100.0, "source": "x"}, "cannot lift"),
    ("inertia", {"value": [[1e-5, 0, 0], [0, 1e-5, 0], [0, 0, 5e-5]], "source": "x"}, "triangle"),
    ("inertia", {"value": [[1e-5, 1e-6, 0], [0, 1e-5, 0], [0, 0, 1e-5]], "source": "x"}, "symmetric"),
    ("drag_lin", {"value": [0.0, 0.0], "source": "x"}, "list of 3"),
    ("masss", {"value": 1.0, "source": "x"}, "unknown field"),
])
def test_validation_errors(key, value, msg):
    with pytest.raises(ConfigError, match=msg):
        vehicle_from_table("bad", _table(**{key: value}))


def test_missing_field_and_unknown_vehicle(tmp_path):
    t = _table()
    del t["rotor_inertia"]
    with pytest.raises(ConfigError, match="missing field 'rotor_inertia'"):
        vehicle_from_table("bad", t)
    with pytest.raises(ConfigError, match="unknown vehicle"):
        load_vehicle("nope")
    f = tmp_path / "v.toml"
    f.write_text("[x\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_vehicle("x", f)


def test_adding_a_vehicle_is_a_table(tmp_path):
    text = resources.files("cfindi.params").joinpath("data/vehicles.toml").read_text("utf-8")
    extra = text.split("[cf21]")[1].split("[cf21.motor_map]")[0]
    f = tmp_path / "v.toml"
    f.write_text("[heavy]" + extra.replace("value = 0.029,", "value = 0.034,"))
    p = load_vehicle("heavy", f)
    assert p.mass == 0.034 and available_vehicles(f) == ["heavy"]


def test_with_revalidates():
    p = load_vehicle("cf21")
    assert p.with_(mass=0.03).mass == 0.03
    with pytest.raises(ConfigError):
        p.with_(mass=float("nan"))


def test_presets_differ_from_cf21_as_documented():
    cf, h, w = load_vehicle("cf21"), load_vehicle("heavy"), load_vehicle("weak_motor")
    assert h.mass == pytest.approx(1.2 * cf.mass)
    assert h.inertia_matrix == pytest.approx(1.3 * cf.inertia_matrix)
    assert h.motor_tau == 0.045
    # quadratic thrust map: thrust at half the motor voltage is a quarter of full
    from cfindi.dynamics.actuators import vmotor_to_thrust, thrust_to_vmotor

    t1, t2 = vmotor_to_thrust(np.array([1.5, 3.0]), h)
    assert t2 == pytest.approx(4 * t1)
    assert thrust_to_vmotor(np.array([t2]), h)[0] == pytest.approx(3.0)
    assert w.motor_scale == (1.0, 1.0, 1.0, 0.8) and cf.motor_scale == (1.0,) * 4
    for p in (h, w):
        assert p.sources["mass"].strip()
    assert "derived from" in h.sources["mass"] and "derived from" in w.sources["motor_scale"]


def test_vehicle_from_file(tmp_path):
    text = _read_text_of("heavy").replace("[heavy]", "[mine]").replace("[heavy.", "[mine.")
    f = tmp_path / "v.toml"
    f.write_text(text)
    p = load_vehicle(str(f))
    assert p.name == "mine" and p.motor_tau == 0.045
    two = tmp_path / "two.toml"
    two.write_text(text + "\n" + text.replace("[mine", "[other"))
    with pytest.raises(ConfigError, match="2 vehicle tables"):
        load_vehicle(str(two))
    assert load_vehicle(f"{two}:other").name == "other"
    with pytest.raises(ConfigError, match="vehicle file not found"):
        load_vehicle(str(tmp_path / "missing.toml"))


def test_motor_scale_range_checked():
    with pytest.raises(ConfigError, match="motor_scale"):
        vehicle_from_table("x", _table(motor_scale={"value": [1, 1, 1, 0.1], "unit": "1",
                                                    "source": "test"}))


def _read_text_of(name: str) -> str:
    """The TOML text of one preset (its table and motor_map) from the shipped file."""
    from importlib import resources

    text = resources.files("cfindi.params").joinpath("data/vehicles.toml").read_text("utf-8")
    start = text.index(f"[{name}]")
    end = text.find("\n[", text.index(f"[{name}.motor_map]"))
    return text[start:] if end < 0 else text[start:end + 1]
