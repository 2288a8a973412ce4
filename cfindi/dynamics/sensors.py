"""Sensors sampled at the controller rate: gyro, accelerometer, attitude, position/velocity
estimates (flow-deck-like noise) and measured rotor speeds, with seeded noise and bias.

All arrays are batched (..., k). Noise is Gaussian, drawn from a ``numpy.random.Generator``
(deterministic for a given seed). Units: SI, body FRD / world NED.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from cfindi.dynamics.rotations import quat_mul, quat_to_euler, rotvec_to_quat
from cfindi.dynamics.state import POS, QUAT, RATES, ROTORS, VEL, check_state
from cfindi.errors import ConfigError


class Measurement(NamedTuple):
    """One sensor sample (arrays with the state's batch shape)."""

    gyro: np.ndarray         #: (..., 3) body rates FRD [rad/s]
    accel: np.ndarray        #: (..., 3) specific force FRD [m/s^2] (about (0,0,-g) in hover)
    quat: np.ndarray         #: (..., 4) attitude estimate [qx,qy,qz,qw] body->NED
    euler: np.ndarray        #: (..., 3) roll, pitch, yaw [rad] (ZYX) of ``quat``
    pos: np.ndarray          #: (..., 3) position estimate NED [m]
    vel: np.ndarray          #: (..., 3) velocity estimate NED [m/s]
    rotor_speed: np.ndarray  #: (..., 4) measured rotor speeds M1..M4 [rad/s]


@dataclass(frozen=True)
class SensorConfig:
    """Noise standard deviations (per sample) and constant biases.

    Defaults (``SensorConfig.crazyflie()``): gyro BMI088 noise density 0.014 deg/s/sqrt(Hz) over a
    250 Hz band = 3.9e-3 rad/s; accelerometer 175 ug/sqrt(Hz) (BMI088 datasheet) over 250 Hz
    = 0.027 m/s^2; attitude estimate 2 mrad; flow-deck position 5 mm and velocity 20 mm/s
    (PMW3901 + VL53L1x Kalman estimate at ~1 m height; order of magnitude, not a measured figure);
    rotor speed 5 rad/s. Biases default to zero.
    """

    gyro_std: float = 0.0
    accel_std: float = 0.0
    att_std: float = 0.0
    pos_std: float = 0.0
    vel_std: float = 0.0
    rotor_std: float = 0.0
    gyro_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for k in ("gyro_std", "accel_std", "att_std", "pos_std", "vel_std", "rotor_std"):
            v = getattr(self, k)
            if not (np.isfinite(v) and v >= 0.0):
                raise ConfigError(f"sensor {k} must be a finite number >= 0, got {v}")
        for k in ("gyro_bias", "accel_bias"):
            if np.shape(getattr(self, k)) != (3,) or not np.all(np.isfinite(getattr(self, k))):
                raise ConfigError(f"sensor {k} must be 3 finite numbers")

    @classmethod
    def ideal(cls) -> "SensorConfig":
        """No noise, no bias."""
        return cls()

    @classmethod
    def crazyflie(cls) -> "SensorConfig":
        """Crazyflie 2.1 + flow-deck-like noise levels (see class docstring)."""
        return cls(gyro_std=3.9e-3, accel_std=0.027, att_std=2e-3, pos_std=5e-3, vel_std=0.02,
                   rotor_std=5.0)

    def scaled(self, factor: float) -> "SensorConfig":
        """All noise standard deviations multiplied by ``factor`` (biases unchanged)."""
        return replace(self, gyro_std=self.gyro_std * factor, accel_std=self.accel_std * factor,
                       att_std=self.att_std * factor, pos_std=self.pos_std * factor,
                       vel_std=self.vel_std * factor, rotor_std=self.rotor_std * factor)

    @property
    def noiseless(self) -> bool:
        return max(self.gyro_std, self.accel_std, self.att_std, self.pos_std, self.vel_std,
                   self.rotor_std) == 0.0


def measure(x: np.ndarray, specific_force: np.ndarray, config: SensorConfig = SensorConfig(),
            rng: np.random.Generator | None = None) -> Measurement:
    """Sample all sensors at state ``x`` (..., 17) given the body specific force (..., 3).

    ``specific_force`` comes from :func:`cfindi.dynamics.plant.specific_force` (or the stepper).
    ``rng`` is required when ``config`` has noise.
    """
    x = check_state(x)
    shape = x.shape[:-1]
    sf = np.broadcast_to(np.asarray(specific_force, dtype=float), (*shape, 3))
    gyro = x[..., RATES] + np.asarray(config.gyro_bias)
    accel = sf + np.asarray(config.accel_bias)
    quat = x[..., QUAT].copy()
    pos = x[..., POS].copy()
    vel = x[..., VEL].copy()
    rotors = x[..., ROTORS].copy()
    if not config.noiseless:
        if rng is None:
            raise ConfigError("sensor noise configured but no numpy Generator given")
        gyro = gyro + config.gyro_std * rng.standard_normal((*shape, 3))
        accel = accel + config.accel_std * rng.standard_normal((*shape, 3))
        if config.att_std > 0.0:
            dq = rotvec_to_quat(config.att_std * rng.standard_normal((*shape, 3)))
            quat = quat_mul(quat, dq)
        pos = pos + config.pos_std * rng.standard_normal((*shape, 3))
        vel = vel + config.vel_std * rng.standard_normal((*shape, 3))
        rotors = rotors + config.rotor_std * rng.standard_normal((*shape, 4))
    return Measurement(gyro=np.asarray(gyro, float), accel=np.asarray(accel, float), quat=quat,
                       euler=quat_to_euler(quat), pos=pos, vel=vel, rotor_speed=rotors)
