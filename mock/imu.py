"""IMU low-pass filters and the estimator's flow-deck-like error model (per vehicle, 1 kHz).

* :class:`Lpf2p`: the firmware's ``lpf2p`` (2-pole Butterworth biquad, fw ``filter.c``), used at
  80 Hz on the gyro and 30 Hz on the accelerometer at 1 kHz (``sensors_bmi088_bmp3xx.c``).
* :class:`EstimateNoise`: the Kalman estimate = truth + first-order Gauss-Markov errors whose
  stationary standard deviations are the plant's ``SensorConfig.crazyflie()`` values
  (flow deck: position 5 mm, velocity 20 mm/s, attitude 2 mrad). Correlation times (mock
  choice, not measured): position 0.5 s, velocity 0.1 s, attitude 0.1 s, so logged values are
  smooth, realistic and never exactly 0. Normals are drawn in blocks from a seeded Generator.
"""
from __future__ import annotations

import math

import numpy as np


class Lpf2p:
    """Three-channel 2-pole Butterworth low-pass at ``cutoff_hz`` sampled at ``rate_hz``."""

    def __init__(self, rate_hz: float, cutoff_hz: float) -> None:
        fr = rate_hz / cutoff_hz
        ohm = math.tan(math.pi / fr)
        c = 1.0 + 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm
        self.b0 = ohm * ohm / c
        self.b1 = 2.0 * self.b0
        self.b2 = self.b0
        self.a1 = 2.0 * (ohm * ohm - 1.0) / c
        self.a2 = (1.0 - 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm) / c
        self.d1 = [0.0, 0.0, 0.0]
        self.d2 = [0.0, 0.0, 0.0]
        self.out = [0.0, 0.0, 0.0]

    def reset(self, value: tuple[float, float, float]) -> None:
        """Start at steady state ``value`` (fw lpf2pReset)."""
        for i in range(3):
            dval = value[i] / (1.0 + self.a1 + self.a2)
            self.d1[i] = self.d2[i] = dval
            self.out[i] = value[i]

    def apply(self, x0: float, x1: float, x2: float) -> list[float]:
        d1, d2, out = self.d1, self.d2, self.out
        for i, x in enumerate((x0, x1, x2)):
            d0 = x - d1[i] * self.a1 - d2[i] * self.a2
            out[i] = d0 * self.b0 + d1[i] * self.b1 + d2[i] * self.b2
            d2[i] = d1[i]
            d1[i] = d0
        return out


class EstimateNoise:
    """AR(1) errors: 3 position [m], 3 velocity [m/s], 3 attitude (small rotation) [rad]."""

    BLOCK = 1024

    def __init__(self, rng: np.random.Generator, dt: float, pos_std: float, vel_std: float,
                 att_std: float, tau_pos: float = 0.5, tau_vel: float = 0.1,
                 tau_att: float = 0.1) -> None:
        self.rng = rng
        a = np.array([math.exp(-dt / tau_pos)] * 3 + [math.exp(-dt / tau_vel)] * 3
                     + [math.exp(-dt / tau_att)] * 3)
        std = np.array([pos_std] * 3 + [vel_std] * 3 + [att_std] * 3)
        self.a = a
        self.b = std * np.sqrt(1.0 - a * a)
        self.e = std * rng.standard_normal(9)  # start in the stationary distribution
        self._buf = np.empty((0, 9))
        self._k = 0

    def step(self) -> np.ndarray:
        if self._k >= len(self._buf):
            self._buf = self.rng.standard_normal((self.BLOCK, 9)) * self.b
            self._k = 0
        self.e = self.a * self.e + self._buf[self._k]
        self._k += 1
        return self.e


class WhiteNoise:
    """Blocks of seeded N(0, std) 6-vectors (gyro 3, accel 3)."""

    BLOCK = 1024

    def __init__(self, rng: np.random.Generator, gyro_std: float, acc_std: float) -> None:
        self.rng = rng
        self.std = np.array([gyro_std] * 3 + [acc_std] * 3)
        self._buf = np.empty((0, 6))
        self._k = 0

    def step(self) -> np.ndarray:
        if self._k >= len(self._buf):
            self._buf = self.rng.standard_normal((self.BLOCK, 6)) * self.std
            self._k = 0
        self._k += 1
        return self._buf[self._k - 1]

class Sensed:
    """What the firmware's state estimator and IMU give the controller (NED/FRD, SI).

    ``pos/vel/quat/gyro/acc`` are 1-D views of the (1, n) arrays ``pos2``... (kernel inputs).
    gyro: filtered body rates [rad/s FRD]; acc: filtered specific force [m/s^2 FRD].
    """

    def __init__(self, g: float = 9.81) -> None:
        self.pos2, self.vel2, self.gyro2 = np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3))
        self.quat2 = np.array([[0.0, 0.0, 0.0, 1.0]])
        self.acc2 = np.array([[0.0, 0.0, -g]])
        self.pos, self.vel, self.quat = self.pos2[0], self.vel2[0], self.quat2[0]
        self.gyro, self.acc = self.gyro2[0], self.acc2[0]
        self.vbat = 4.2


def small_rotation(quat: np.ndarray, err: np.ndarray) -> np.ndarray:
    """``quat`` (qx, qy, qz, qw) times the small rotation ``err`` [rad] (q * [err/2, 1]),
    normalised: the attitude estimate's error."""
    qx, qy, qz, qw = quat
    hx, hy, hz = 0.5 * err[0], 0.5 * err[1], 0.5 * err[2]
    q = np.array([qw * hx + qx + qy * hz - qz * hy, qw * hy - qx * hz + qy + qz * hx,
                  qw * hz + qx * hy - qy * hx + qz, qw - qx * hx - qy * hy - qz * hz])
    return q / math.sqrt(float(q @ q))
