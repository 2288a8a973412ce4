"""1S LiPo battery behind the mock: open-circuit voltage vs charge, internal resistance, load.

Mock model (no measured Crazyflie data; orders of magnitude, documented in docs/mock.md):
* capacity 250 mAh (Crazyflie 2.1 stock battery, Bitcraze product page);
* OCV(SoC) of a generic LiPo cell (4.2 V full, 3.7 V at 20 %, 3.0 V empty);
* internal + connector resistance 0.15 ohm (typical 250 mAh 15C cell);
* current = 0.1 A electronics + per motor 0.5 A * (T_i / 0.0711 N)^1.5 (momentum-theory
  power ~ T^1.5, scaled so that hover draws ~2.1 A, i.e. the ~7 min flight time Bitcraze quotes).
Terminal voltage = OCV - I R, sensed through a 10 ms first-order lag (pm.vbat).
"""
from __future__ import annotations

import bisect

_SOC = (0.0, 0.05, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0)
_OCV = (3.0, 3.45, 3.6, 3.7, 3.8, 3.9, 4.02, 4.2)


def _interp(x: float, xs: tuple[float, ...], ys: tuple[float, ...]) -> float:
    """Piecewise-linear interpolation, clamped at the ends (scalar np.interp)."""
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    i = bisect.bisect_right(xs, x)
    f = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
    return ys[i - 1] + f * (ys[i] - ys[i - 1])


class Battery:
    """State of charge [0..1], current [A], terminal and sensed voltage [V]."""

    def __init__(self, soc: float = 1.0, capacity_mah: float = 250.0, r_int: float = 0.15,
                 hover_thrust: float = 0.0711) -> None:
        self.capacity_c = capacity_mah * 3.6
        self.r_int = r_int
        self.hover_thrust = hover_thrust
        self.soc = min(1.0, max(0.0, float(soc)))
        self.current = 0.1
        self.v_term = self.ocv
        self.v_sensed = self.v_term

    @property
    def ocv(self) -> float:
        return _interp(self.soc, _SOC, _OCV)

    def step(self, motor_thrust: list[float], dt: float) -> float:
        """Advance by ``dt`` [s] with per-motor thrusts [N]; returns the sensed voltage."""
        i = 0.1
        for t in motor_thrust:
            if t > 0.0:
                i += 0.5 * (t / self.hover_thrust) ** 1.5
        self.current = i
        self.soc = max(0.0, self.soc - i * dt / self.capacity_c)
        self.v_term = self.ocv - i * self.r_int
        self.v_sensed += (self.v_term - self.v_sensed) * min(1.0, dt / 0.01)
        return self.v_sensed

    def level_percent(self) -> int:
        """fw pm: charge estimate from the (sensed) voltage through the OCV table."""
        return int(round(100.0 * _interp(self.v_sensed, _OCV, _SOC)))
