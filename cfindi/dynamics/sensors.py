"""Sensors sampled at the controller rate: gyro, accelerometer, attitude, position/velocity
estimates (flow-deck-like noise) and measured rotor speeds, with seeded noise and bias.

All arrays are batched (..., k). Noise is Gaussian, drawn from a ``numpy.random.Generator``
(deterministic for a given seed). Units: SI, body FRD / world NED.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
from numba import njit

from cfindi.dynamics.rotations import quat_to_euler
from cfindi.dynamics.state import NX, check_state
from cfindi.errors import ConfigError

# Flat measurement layout (..., N_MEAS): identical to cfindi.control.base (checked by a test).
MEAS_POS = slice(0, 3)
MEAS_VEL = slice(3, 6)
MEAS_QUAT = slice(6, 10)
MEAS_GYRO = slice(10, 13)
MEAS_ACC = slice(13, 16)
MEAS_ROTOR = slice(16, 20)
MEAS_VBAT = 20
N_MEAS = 21
#: standard-normal draws per vehicle and sample: gyro 3, acc 3, attitude 3, pos 3, vel 3, rotor 4
N_NOISE = 19
Z_ROTOR = 15  #: first rotor-speed draw: a measurement without a rotor sensor uses draws 0..14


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
    no rotor-speed sensor (the Crazyflie 2.1 has none: rotor entries NaN). Biases default to zero.
    A rotor-speed sensor is modelled with ``rotor_measured=True`` and ``rotor_std`` [rad/s].
    """

    gyro_std: float = 0.0
    accel_std: float = 0.0
    att_std: float = 0.0
    pos_std: float = 0.0
    vel_std: float = 0.0
    rotor_std: float = 0.0
    rotor_measured: bool = True    #: False -> rotor entries are NaN (no rotor-speed sensor)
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
                   rotor_std=0.0, rotor_measured=False)

    def scaled(self, factor: float) -> "SensorConfig":
        """All noise standard deviations multiplied by ``factor`` (biases unchanged)."""
        return replace(self, gyro_std=self.gyro_std * factor, accel_std=self.accel_std * factor,
                       att_std=self.att_std * factor, pos_std=self.pos_std * factor,
                       vel_std=self.vel_std * factor, rotor_std=self.rotor_std * factor)

    def vector(self) -> np.ndarray:
        """Packed kernel configuration (13,): six std devs, gyro bias, accel bias, rotor flag."""
        return np.array([self.gyro_std, self.accel_std, self.att_std, self.pos_std, self.vel_std,
                         self.rotor_std, *self.gyro_bias, *self.accel_bias,
                         1.0 if self.rotor_measured else 0.0])

    @property
    def noiseless(self) -> bool:
        return max(self.gyro_std, self.accel_std, self.att_std, self.pos_std, self.vel_std,
                   self.rotor_std) == 0.0


@njit(cache=True, fastmath=False, nogil=True)
def measure1(xi, sfi, z, cfg, vbat, o):
    """One vehicle's flat measurement o (N_MEAS,) from state xi (17,), body specific force
    sfi (3,) [m/s^2], standard-normal draws z (N_NOISE,), config cfg (13,), vbat [V]."""
    for k in range(3):
        o[k] = xi[k] + cfg[3] * z[9 + k]
        o[3 + k] = xi[3 + k] + cfg[4] * z[12 + k]
        o[10 + k] = xi[10 + k] + cfg[6 + k] + cfg[0] * z[k]
        o[13 + k] = sfi[k] + cfg[9 + k] + cfg[1] * z[3 + k]
    # attitude: q (x) dq with dq the quaternion of the small rotation vector att_std * z
    qx, qy, qz, qw = xi[6], xi[7], xi[8], xi[9]
    ax, ay, az = cfg[2] * z[6], cfg[2] * z[7], cfg[2] * z[8]
    ang = np.sqrt(ax * ax + ay * ay + az * az)
    if ang > 0.0:
        s = np.sin(0.5 * ang) / ang
        bx, by, bz, bw = ax * s, ay * s, az * s, np.cos(0.5 * ang)
        o[6] = qw * bx + qx * bw + qy * bz - qz * by
        o[7] = qw * by - qx * bz + qy * bw + qz * bx
        o[8] = qw * bz + qx * by - qy * bx + qz * bw
        o[9] = qw * bw - qx * bx - qy * by - qz * bz
    else:
        o[6], o[7], o[8], o[9] = qx, qy, qz, qw
    for j in range(4):
        o[16 + j] = xi[13 + j] + cfg[5] * z[15 + j] if cfg[12] != 0.0 else np.nan
    o[20] = vbat


@njit(cache=True, fastmath=False, nogil=True)
def fill_measurement_kernel(x, sf, noise, cfg, vbat, out):
    """Flat measurements out (n, N_MEAS) from states x (n, 17), specific force sf (n, 3),
    standard-normal draws noise (n|1, N_NOISE) (zeros -> ideal), config cfg (13,), vbat [V]."""
    n = x.shape[0]
    nn = 1 if noise.shape[0] > 1 else 0
    for i in range(n):
        measure1(x[i], sf[i], noise[i * nn], cfg, vbat, out[i])


def measure_flat(x: np.ndarray, specific_force: np.ndarray, config: SensorConfig = SensorConfig(),
                 rng: np.random.Generator | None = None, vbat: float = np.nan) -> np.ndarray:
    """Flat measurement (..., N_MEAS) in the controller layout (cfindi.control.base)."""
    x = check_state(x)
    shape = x.shape[:-1]
    n = int(np.prod(shape)) if shape else 1
    sf = np.ascontiguousarray(np.broadcast_to(np.asarray(specific_force, float), (*shape, 3))
                              .reshape(n, 3))
    if config.noiseless:
        noise = np.zeros((1, N_NOISE))
    else:
        if rng is None:
            raise ConfigError("sensor noise configured but no numpy Generator given")
        noise = rng.standard_normal((n, N_NOISE))
    out = np.empty((n, N_MEAS))
    fill_measurement_kernel(np.ascontiguousarray(x.reshape(n, NX)), sf, noise, config.vector(),
                            float(vbat), out)
    return out.reshape(*shape, N_MEAS)


def measure(x: np.ndarray, specific_force: np.ndarray, config: SensorConfig = SensorConfig(),
            rng: np.random.Generator | None = None) -> Measurement:
    """Sample all sensors at state ``x`` (..., 17) given the body specific force (..., 3).

    ``specific_force`` comes from :func:`cfindi.dynamics.plant.specific_force` (or the stepper).
    ``rng`` is required when ``config`` has noise. Same kernel as the simulator uses.
    """
    m = measure_flat(x, specific_force, config, rng)
    quat = m[..., MEAS_QUAT]
    return Measurement(gyro=m[..., MEAS_GYRO], accel=m[..., MEAS_ACC], quat=quat,
                       euler=quat_to_euler(quat), pos=m[..., MEAS_POS], vel=m[..., MEAS_VEL],
                       rotor_speed=m[..., MEAS_ROTOR])


# ----- counter-based noise (per-vehicle streams independent of the batch) ------------------
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


@njit(cache=True, fastmath=False, nogil=True, inline="always")
def _mix64(z):
    """splitmix64 finaliser (uint64 -> uint64, a bijection with good avalanche)."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True, fastmath=False, nogil=True, inline="always")
def _vehicle_key(seed, vid):
    return _mix64(np.uint64(seed) * _GOLDEN + np.uint64(vid))


@njit(cache=True, fastmath=False, nogil=True, inline="always")
def _keyed_uniform(key, stream, k):
    h = _mix64(key + np.uint64(stream) * _GOLDEN + np.uint64(k))
    return float(h >> np.uint64(11)) * (1.0 / 9007199254740992.0)


# fdlibm's minimax kernels (FreeBSD msun k_sin.c / k_cos.c, |x| <= pi/4, error < 1 ulp)
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@njit(cache=True, fastmath=False, nogil=True, inline="always")
def _cos_sin_2pi(u):
    """(cos, sin) of 2 pi u for u in [0, 1): exact reduction u = q/4 + r (|r| <= 1/8, no
    rounding: u is a multiple of 2^-53), fdlibm kernels on x = 2 pi r, quadrant by selects.
    Within ~1e-16 of the true values (libm sin/cos of the rounded 2 pi u differ from them by up
    to ~7e-16), ~3x cheaper than the two libm calls (docs/core-plant-sim.md)."""
    q = int(u * 4.0 + 0.5)
    x = (u - 0.25 * q) * (2.0 * np.pi)
    z = x * x
    w = z * z
    rs = _S2 + z * (_S3 + z * _S4) + z * w * (_S5 + z * _S6)
    s = x + z * x * (_S1 + z * rs)
    rc = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    w1 = 1.0 - hz
    c = w1 + (((1.0 - w1) - hz) + z * rc)
    odd = (q & 1) == 1
    sg = 1.0 - 2.0 * ((q >> 1) & 1)
    sn = c if odd else s
    cs = -s if odd else c
    return cs * sg, sn * sg


@njit(cache=True, fastmath=False, nogil=True)
def counter_uniform(seed, vid, stream, k):
    """Uniform draw in [0, 1) that is a pure function of (seed, vehicle id, stream, k) (ints >= 0)."""
    return _keyed_uniform(_vehicle_key(seed, vid), stream, k)


@njit(cache=True, fastmath=False, nogil=True, error_model="numpy")
def counter_normals(seed, vid, m, z):
    """z (N_NOISE,) <- standard-normal draws of sample ``m`` of vehicle ``vid`` (Box-Muller on
    counter_uniform streams 1 + 2m and 2 + 2m): the same numbers whatever batch or chunk the
    vehicle is simulated in."""
    counter_normals_n(seed, vid, m, z, z.shape[0])


@njit(cache=True, fastmath=False, nogil=True, error_model="numpy", inline="always")
def counter_normals_n(seed, vid, m, z, nz):
    """:func:`counter_normals` for the first ``nz`` entries only (rounded up to a Box-Muller
    pair; each entry is a pure function of its index, so the computed ones are the same bits):
    a measurement without a rotor-speed sensor needs draws 0..Z_ROTOR-1 (2 of 10 pairs fewer
    of log/sqrt/sin/cos, the measured bulk of a noisy Monte Carlo's CPU time)."""
    key = _vehicle_key(seed, vid)
    for c in range(0, min(nz, z.shape[0]), 2):
        u1 = 1.0 - _keyed_uniform(key, 1 + 2 * m, c)  # (0, 1]
        u2 = _keyed_uniform(key, 2 + 2 * m, c)
        r = np.sqrt(-2.0 * np.log(u1))
        cs, sn = _cos_sin_2pi(u2)
        z[c] = r * cs
        if c + 1 < z.shape[0]:
            z[c + 1] = r * sn


@njit(cache=True, fastmath=False, nogil=True)
def counter_normals_batch(seed, ids, m, out):
    """out (n, N_NOISE) <- :func:`counter_normals` of sample ``m`` for vehicle ids (n,)."""
    for i in range(ids.shape[0]):
        counter_normals(seed, ids[i], m, out[i])
