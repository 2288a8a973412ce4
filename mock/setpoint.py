"""The firmware's setpoint_t (``stabilizer_types.h``) and the commander's priority queue.

Frames and units are the firmware's: world ENU [m, m/s, m/s^2], attitude in degrees with the
legacy pitch sign (+ = nose up, i.e. equal to the NED pitch), attitude rates in deg/s, thrust in
motor units (0..65535 scale). Conversion to the science frames happens in the vehicle.
"""
from __future__ import annotations

from dataclasses import dataclass, field

DISABLE, ABS, VELOCITY = 0, 1, 2  #: stab_mode_t

PRIORITY_DISABLE = 0  #: fw COMMANDER_PRIORITY_DISABLE (also the "relaxed" level)
PRIORITY_HIGHLEVEL = 1  #: fw COMMANDER_PRIORITY_HIGHLEVEL
PRIORITY_CRTP = 2  #: fw COMMANDER_PRIORITY_CRTP


@dataclass(slots=True)
class Setpoint:
    """Mirror of setpoint_t; the default instance is the null setpoint (motors off)."""

    mode_x: int = DISABLE
    mode_y: int = DISABLE
    mode_z: int = DISABLE
    mode_roll: int = DISABLE
    mode_pitch: int = DISABLE
    mode_yaw: int = DISABLE
    mode_quat: int = DISABLE
    position: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    velocity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    acceleration: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    attitude: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # roll, pitch, yaw
    attitude_rate: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    quat: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0, 1.0])
    thrust: float = 0.0
    velocity_body: bool = False
    timestamp_ms: float = 0.0
    source: str = "none"  #: which decoder produced it (for logs/tests)

    def copy(self) -> Setpoint:
        return Setpoint(self.mode_x, self.mode_y, self.mode_z, self.mode_roll, self.mode_pitch,
                        self.mode_yaw, self.mode_quat, list(self.position), list(self.velocity),
                        list(self.acceleration), list(self.attitude), list(self.attitude_rate),
                        list(self.quat), self.thrust, self.velocity_body, self.timestamp_ms,
                        self.source)

    @property
    def is_null(self) -> bool:
        return (self.mode_x == self.mode_y == self.mode_z == DISABLE and self.thrust == 0.0
                and self.mode_roll == self.mode_pitch == DISABLE)


class Commander:
    """Priority arbitration of fw ``commander.c``: a setpoint is accepted if its priority is
    >= the current one; CRTP setpoints stop the high-level planner (``on_crtp``);
    :meth:`relax` (notify-setpoint-stop) lowers the priority so the HL commander can take over.
    """

    def __init__(self) -> None:
        self.setpoint = Setpoint()
        self.priority = PRIORITY_DISABLE
        self.on_crtp = None  # callable(): stop the HL planner

    def set(self, sp: Setpoint, priority: int, now_ms: float) -> bool:
        if priority < self.priority:
            return False
        sp.timestamp_ms = now_ms
        self.setpoint = sp
        self.priority = priority
        if priority >= PRIORITY_CRTP and self.on_crtp is not None:
            self.on_crtp()
        return True

    def relax(self) -> None:
        self.priority = PRIORITY_DISABLE

    def reset(self) -> None:
        self.setpoint = Setpoint()
        self.priority = PRIORITY_DISABLE

    def age_ms(self, now_ms: float) -> float:
        return now_ms - self.setpoint.timestamp_ms
