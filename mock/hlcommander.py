"""High-level commander planner (fw ``crtp_commander_high_level.c``, ``planner.c``, ``pptraj.c``).

Each manoeuvre is one 7th-order polynomial per axis (x, y, z, yaw) from the current planner
state (position, velocity, acceleration; jerk 0) to rest at the goal, as the firmware's
``plan_go_to_from`` / ``plan_takeoff`` / ``plan_land``. Takeoff/land with a velocity derive
the duration from the height difference. Uploaded poly4d trajectories (memory 0x12, 132 bytes a
piece) can be started. States as fw ``planner.h``: DISABLED (boot, or overridden by a CRTP
DISABLED (boot: publishes nothing), STOPPED (STOP command, a finished landing, or preempted by a
CRTP setpoint as since fw PR #1298: publishes null setpoints, i.e. motors off, accepted once the
priority is relaxed), FLYING/LANDING (publishes position/velocity/acceleration/yaw at
100 Hz, priority HIGHLEVEL). While disabled or stopped the planner follows the state estimate,
so the next manoeuvre starts from where the vehicle is. World ENU [m], yaw [rad].
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np

DISABLED, STOPPED, FLYING, LANDING = 0, 1, 2, 3
POLY4D_SIZE = 132  # 8 coefficients x 4 axes (float32) + duration


def _poly7(p0: float, v0: float, a0: float, p1: float, T: float) -> np.ndarray:
    """Coefficients c0..c7 of p(t) with p,v,a,j = (p0,v0,a0,0) at 0 and (p1,0,0,0) at T."""
    c = np.zeros(8)
    c[0], c[1], c[2] = p0, v0, a0 / 2.0
    # remaining c4..c7 from the end conditions (c3 = 0 for zero initial jerk)
    M = np.array([[T ** k * math.comb(k, d) * math.factorial(d) / T ** d if k >= d else 0.0
                   for k in range(4, 8)] for d in range(4)])
    rhs = np.array([p1 - (c[0] + c[1] * T + c[2] * T * T), -(c[1] + 2 * c[2] * T), -2 * c[2], 0.0])
    c[4:] = np.linalg.solve(M, rhs)
    return c


def _eval(c: np.ndarray, t: float) -> tuple[float, float, float]:
    p = np.polynomial.polynomial.polyval(t, c)
    dc = np.polynomial.polynomial.polyder(c)
    return p, np.polynomial.polynomial.polyval(t, dc), np.polynomial.polynomial.polyval(
        t, np.polynomial.polynomial.polyder(dc))


@dataclass
class Piece:
    coeffs: np.ndarray  # (4, 8): x, y, z, yaw
    duration: float


class HighLevelCommander:
    """Planner state and commands; times in sim seconds."""

    def __init__(self) -> None:
        self.state = DISABLED
        self.pieces: list[Piece] = []
        self.t0 = 0.0
        self.timescale = 1.0
        self.reversed = False
        self.origin = np.zeros(4)
        self.trajectories: dict[int, tuple[int, int, int]] = {}  # id -> (type, offset, n)
        self._last = np.zeros((4, 3))  # [axis][p, v, a] of the latest evaluation
        self.finished = True
        self.v_takeoff = self.v_land = 0.5  # hlCommander.vtoff / vland [m/s]

    # -- state ------------------------------------------------------------------------------
    def tell_state(self, pos: list[float], vel: list[float], yaw: float) -> None:
        """fw crtpCommanderHighLevelTellState: continue from the vehicle's current state."""
        self._last[:3, 0] = pos
        self._last[:3, 1] = vel
        self._last[:3, 2] = 0.0
        self._last[3] = (yaw, 0.0, 0.0)

    def stop(self) -> None:
        """STOP command / finished landing: motors off (null setpoints) until the next plan."""
        self.state = STOPPED
        self.pieces = []

    def disable(self) -> None:
        """A CRTP setpoint took over (fw crtpCommanderHighLevelStop): publish nothing."""
        self.state = DISABLED
        self.pieces = []

    @property
    def active(self) -> bool:
        """Following a plan (supervisor bit 8: includes landing)."""
        return self.state in (FLYING, LANDING)

    @property
    def disabled(self) -> bool:
        return self.state == DISABLED

    @property
    def stopped(self) -> bool:
        return self.state == STOPPED

    # -- planning ---------------------------------------------------------------------------
    def _plan_to(self, goal: np.ndarray, duration: float, now: float, state: int,
                 linear: bool = False) -> int:
        if not (duration > 0 and math.isfinite(duration)) or not np.all(np.isfinite(goal)):
            return 22  # EINVAL
        if not self.active:
            self._last[:, 2] = 0.0  # from the estimate: position and velocity, no acceleration
        yaw0 = self._last[3, 0]
        goal = goal.copy()
        goal[3] = yaw0 + math.remainder(goal[3] - yaw0, 2 * math.pi)  # shortest turn
        if linear:  # fw GO_TO_2 linear: constant velocity from the current position to the goal
            coeffs = np.zeros((4, 8))
            coeffs[:, 0] = self._last[:, 0]
            coeffs[:, 1] = (goal - self._last[:, 0]) / duration
        else:
            coeffs = np.array([_poly7(*self._last[i], goal[i], duration) for i in range(4)])
        self.pieces = [Piece(coeffs, duration)]
        self.t0, self.timescale, self.reversed = now, 1.0, False
        self.origin = np.zeros(4)
        self.state = state
        self.finished = False
        return 0

    def takeoff(self, height: float, yaw: float | None, duration: float, now: float,
                velocity: float | None = None, relative: bool = False) -> int:
        """fw plan_takeoff: refused (1) while following a plan."""
        if self.active:
            return 1
        pos = self._last[:3, 0]
        z = pos[2] + height if relative else height
        if velocity is not None:
            duration = abs(z - pos[2]) / (velocity if velocity > 0 else self.v_takeoff)
        y = self._last[3, 0] if yaw is None else yaw
        return self._plan_to(np.array([pos[0], pos[1], z, y]), duration, now, FLYING)

    def land(self, height: float, yaw: float | None, duration: float, now: float,
             velocity: float | None = None, relative: bool = False) -> int:
        """fw plan_land: refused (1) unless following a plan."""
        if not self.active:
            return 1
        pos = self._last[:3, 0]
        z = pos[2] - height if relative else height
        if velocity is not None:
            duration = abs(pos[2] - z) / (velocity if velocity > 0 else self.v_land)
        y = self._last[3, 0] if yaw is None else yaw
        return self._plan_to(np.array([pos[0], pos[1], z, y]), duration, now, LANDING)

    def go_to(self, x: float, y: float, z: float, yaw: float, duration: float, relative: bool,
              now: float, linear: bool = False) -> int:
        goal = np.array([x, y, z, yaw], dtype=float)
        if relative:
            goal += self._last[:, 0]
        return self._plan_to(goal, duration, now, FLYING, linear)

    def define_trajectory(self, traj_id: int, ttype: int, offset: int, n_pieces: int) -> int:
        if ttype != 0:
            return 22  # only poly4d (compressed trajectories are not emulated)
        self.trajectories[traj_id] = (ttype, offset, n_pieces)
        return 0

    def start_trajectory(self, traj_id: int, timescale: float, relative: bool, reverse: bool,
                         memory: bytes, now: float) -> int:
        if traj_id not in self.trajectories:
            return 2  # ENOENT
        _, offset, n = self.trajectories[traj_id]
        pieces = []
        for k in range(n):
            raw = memory[offset + k * POLY4D_SIZE: offset + (k + 1) * POLY4D_SIZE]
            if len(raw) < POLY4D_SIZE:
                return 22
            vals = struct.unpack("<33f", raw)
            pieces.append(Piece(np.array(vals[:32], dtype=float).reshape(4, 8), vals[32]))
        if not pieces or not timescale > 0:
            return 22
        self.pieces, self.t0, self.timescale, self.reversed = pieces, now, timescale, reverse
        self.origin = self._last[:, 0].copy() if relative else np.zeros(4)
        if relative:
            self.origin -= self._eval_pieces(0.0)[:, 0]
        self.state, self.finished = FLYING, False
        return 0

    # -- evaluation (100 Hz) ----------------------------------------------------------------
    def _eval_pieces(self, t: float) -> np.ndarray:
        total = sum(p.duration for p in self.pieces)
        t = min(max(t, 0.0), total)
        if self.reversed:
            t = total - t
        for piece in self.pieces:
            if t <= piece.duration or piece is self.pieces[-1]:
                out = np.array([_eval(piece.coeffs[i], min(t, piece.duration)) for i in range(4)])
                if self.reversed:
                    out[:, 1] = -out[:, 1]
                return out
            t -= piece.duration
        return self._last.copy()

    def evaluate(self, now: float) -> tuple[np.ndarray, bool] | None:
        """(state [axis][p,v,a], landing finished) at ``now``, or None when not following a plan."""
        if not self.active or not self.pieces:
            return None
        total = sum(p.duration for p in self.pieces) / self.timescale
        t = (now - self.t0)
        ev = self._eval_pieces(t * self.timescale)
        ev[:, 1] *= self.timescale
        ev[:, 2] *= self.timescale ** 2
        ev[:, 0] += self.origin
        self._last = ev
        done = t >= total
        if done:
            self.finished = True
        if done and self.state == LANDING:
            self.stop()
            return ev, True
        return ev, False
