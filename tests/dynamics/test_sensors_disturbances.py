"""Sensors (noise statistics, determinism, ideal values) and disturbance schedules."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.dynamics import plant
from cfindi.dynamics.disturbances import Disturbance, Gust, Step
from cfindi.dynamics.sensors import SensorConfig, measure
from cfindi.dynamics.state import ROTORS, hover_state
from cfindi.errors import ConfigError
from cfindi.params import load_vehicle


def test_ideal_sensors_in_hover():
    p = load_vehicle("cf21")
    x = hover_state(p, position=(1, 2, -1), yaw=0.5)
    sf = plant.specific_force(x, x[ROTORS], params=p)
    m = measure(x, sf)
    assert m.accel == pytest.approx([0, 0, -p.gravity])
    assert m.gyro == pytest.approx([0, 0, 0])
    assert m.euler == pytest.approx([0, 0, 0.5])
    assert m.pos == pytest.approx([1, 2, -1])


def test_noise_statistics_bias_and_seed():
    p = load_vehicle("cf21")
    x = hover_state(p, batch=20000)
    sf = plant.specific_force(x, x[..., ROTORS], params=p)
    cfg = SensorConfig.crazyflie().__class__(**{**SensorConfig.crazyflie().__dict__,
                                               "gyro_bias": (0.01, 0.0, -0.02)})
    m1 = measure(x, sf, cfg, np.random.default_rng(7))
    m2 = measure(x, sf, cfg, np.random.default_rng(7))
    np.testing.assert_array_equal(m1.gyro, m2.gyro)
    assert m1.gyro.mean(axis=0) == pytest.approx([0.01, 0.0, -0.02], abs=2e-4)
    assert m1.gyro.std(axis=0) == pytest.approx(np.full(3, cfg.gyro_std), rel=0.03)
    assert m1.pos.std(axis=0) == pytest.approx(np.full(3, cfg.pos_std), rel=0.03)
    assert np.linalg.norm(m1.quat, axis=-1) == pytest.approx(1.0)
    assert m1.euler[:, 0].std() == pytest.approx(cfg.att_std, rel=0.05)
    with pytest.raises(ConfigError, match="Generator"):
        measure(x[0], sf[0], cfg)
    with pytest.raises(ConfigError):
        SensorConfig(gyro_std=float("nan"))


def test_disturbance_schedule():
    d = Disturbance(mass=(Step(1.0, 2.0, 0.005),), force=(Step(0.5, value=(0.01, 0, 0)),),
                    wind=(1.0, 0.0, 0.0), gusts=(Gust(3.0, 1.0, (0.0, 2.0, 0.0)),))
    assert d.at(0.0)[6] == 0.0 and d.at(1.5)[6] == 0.005 and d.at(2.0)[6] == 0.0
    assert d.at(0.6)[0] == 0.01
    assert d.at(3.5)[7:10] == pytest.approx([1.0, 2.0, 0.0])
    assert d.at(3.0)[8] == pytest.approx(0.0) and not d.is_static
    assert Disturbance(wind=(1, 0, 0)).is_static
    with pytest.raises(ConfigError):
        Disturbance(force=(Step(0.0, value=1.0),))
    m = Disturbance.mass_step(0.005, 1.0, 3.0)
    assert m.at(2.0)[6] == 0.005


def test_measurement_layout_matches_controller_protocol():
    from cfindi.control import base
    from cfindi.dynamics import sensors as S

    assert (S.MEAS_POS, S.MEAS_VEL, S.MEAS_QUAT, S.MEAS_GYRO, S.MEAS_ACC, S.MEAS_ROTOR,
            S.MEAS_VBAT, S.N_MEAS) == (base.M_POS, base.M_VEL, base.M_QUAT, base.M_GYRO,
                                       base.M_ACC, base.M_ROTOR, base.M_VBAT, base.N_MEAS)
    p = load_vehicle("cf21")
    x = hover_state(p)
    m = S.measure_flat(x, [0, 0, -9.81], SensorConfig(rotor_measured=False), vbat=3.9)
    assert np.all(np.isnan(m[base.M_ROTOR])) and m[base.M_VBAT] == 3.9


def test_rotor_speed_sensor_optional():
    from cfindi.dynamics import sensors as S

    p = load_vehicle("cf21")
    x = hover_state(p, batch=5000)
    assert np.all(np.isnan(S.measure_flat(x, [0, 0, -9.81], SensorConfig.crazyflie(),
                                          np.random.default_rng(0))[..., S.MEAS_ROTOR]))
    cfg = SensorConfig(rotor_std=5.0, rotor_measured=True)
    m = S.measure_flat(x, [0, 0, -9.81], cfg, np.random.default_rng(0))[..., S.MEAS_ROTOR]
    assert (m - x[..., ROTORS]).std() == pytest.approx(5.0, rel=0.03)
