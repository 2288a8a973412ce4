"""Controller protocol and the flat measurement / reference layouts used by ``simulate()``.

Every controller (thesis-form INDI, firmware-form INDI, firmware PID) is driven the same way::

    ctrl = ThesisINDI(vehicle, gains)            # or FirmwareINDI(...), FirmwarePID(...)
    state = ctrl.init(batch_shape)               # (..., ctrl.n_state) float64
    state, u = ctrl.step(state, meas, ref)       # pure: returns a new state and the command
    ctrl.step_inplace(state, meas, ref, u_out)   # fast path: overwrites state and u_out
    signals = ctrl.log(state)                    # dict name -> (...,) internal signals

``step`` must be called at ``ctrl.rate_hz`` (the controller counts its own sub-rates inside).
``u`` (..., 4) is per motor M1..M4 in the unit named by ``ctrl.output``:

* ``"rotor_speed"``: commanded rotor speed [rad/s] (the plant input), thesis form;
* ``"pwm"``: per-motor PWM ratio 0..65535 after the firmware's mixer, battery compensation and
  cap; the simulator converts it with ``cfindi.dynamics.actuators``.

Measurements and references are flat float64 arrays ``(..., N_MEAS)`` / ``(..., N_REF)`` (any
leading batch shape) so the numba kernels can take them without Python overhead. Build them
with :func:`pack_measurement` / :func:`pack_reference` or fill the slices below directly.
Conventions: SI, world NED, body FRD, quaternion [qx, qy, qz, qw] body -> world.
"""
from __future__ import annotations

from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

# --- measurement layout (..., N_MEAS) -------------------------------------------------------
M_POS = slice(0, 3)  #: position, world NED [m]
M_VEL = slice(3, 6)  #: velocity, world NED [m/s]
M_QUAT = slice(6, 10)  #: attitude quaternion [qx, qy, qz, qw], body FRD -> world NED
M_GYRO = slice(10, 13)  #: body rates p, q, r, FRD [rad/s]
M_ACC = slice(13, 16)  #: accelerometer specific force, body FRD [m/s^2] (≈ [0, 0, -g] at hover)
M_ROTOR = slice(16, 20)  #: measured rotor speeds M1..M4 [rad/s]; NaN when not measured
M_VBAT = 20  #: battery voltage [V] (firmware form: battery compensation); NaN -> 4.2 V
N_MEAS = 21

# --- reference layout (..., N_REF) ----------------------------------------------------------
R_POS = slice(0, 3)  #: position reference, NED [m]
R_VEL = slice(3, 6)  #: velocity feed-forward, NED [m/s]
R_ACC = slice(6, 9)  #: acceleration feed-forward, NED [m/s^2]
R_YAW = 9  #: yaw (heading) reference, NED [rad]
R_ROLL = 10  #: roll reference [rad] (attitude mode only)
R_PITCH = 11  #: pitch reference [rad] (attitude mode only)
R_THRUST = 12  #: collective thrust reference [N] (attitude mode only)
R_MODE = 13  #: MODE_POSITION, MODE_ATTITUDE or MODE_VELOCITY
N_REF = 14

MODE_POSITION = 0.0  #: outer loop active: position (+ velocity/acceleration feed-forward) and yaw
MODE_ATTITUDE = 1.0  #: outer loop bypassed: roll, pitch, yaw [rad] and thrust [N] to the inner loop
MODE_VELOCITY = 2.0  #: outer loop on the velocity reference R_VEL only (no position P), and yaw

OUTPUT_ROTOR_SPEED = "rotor_speed"
OUTPUT_PWM = "pwm"


class Measurement(NamedTuple):
    """Readable view of a measurement (each field with the leading batch shape)."""

    pos: np.ndarray
    vel: np.ndarray
    quat: np.ndarray
    gyro: np.ndarray
    acc: np.ndarray
    rotor: np.ndarray
    vbat: np.ndarray


class Reference(NamedTuple):
    """Readable view of a reference (each field with the leading batch shape)."""

    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    yaw: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    thrust: np.ndarray
    mode: np.ndarray


def _bshape(*arrays: object) -> tuple[int, ...]:
    shapes = [np.shape(a)[:-1] for a in arrays if a is not None and np.ndim(a) >= 1]
    return np.broadcast_shapes(*shapes) if shapes else ()


def pack_measurement(pos: np.ndarray, vel: np.ndarray, quat: np.ndarray, gyro: np.ndarray,
                     acc: np.ndarray, rotor: np.ndarray | None = None,
                     vbat: np.ndarray | float | None = None) -> np.ndarray:
    """Flat measurement (..., N_MEAS); units/frames as the M_* slices. rotor=None -> NaN."""
    shape = _bshape(pos, vel, quat, gyro, acc, rotor)
    m = np.full(shape + (N_MEAS,), np.nan)
    m[..., M_POS] = pos
    m[..., M_VEL] = vel
    m[..., M_QUAT] = quat
    m[..., M_GYRO] = gyro
    m[..., M_ACC] = acc
    if rotor is not None:
        m[..., M_ROTOR] = rotor
    m[..., M_VBAT] = 4.2 if vbat is None else vbat
    return m


def pack_reference(pos: np.ndarray | None = None, vel: np.ndarray | None = None,
                   acc: np.ndarray | None = None, yaw: np.ndarray | float = 0.0,
                   roll: np.ndarray | float = 0.0, pitch: np.ndarray | float = 0.0,
                   thrust: np.ndarray | float = 0.0, mode: np.ndarray | float = MODE_POSITION,
                   batch_shape: tuple[int, ...] = ()) -> np.ndarray:
    """Flat reference (..., N_REF); omitted vectors are zero. Units/frames as the R_* slots."""
    shape = np.broadcast_shapes(batch_shape, _bshape(pos, vel, acc),
                                *(np.shape(s) for s in (yaw, roll, pitch, thrust, mode)))
    r = np.zeros(shape + (N_REF,))
    if pos is not None:
        r[..., R_POS] = pos
    if vel is not None:
        r[..., R_VEL] = vel
    if acc is not None:
        r[..., R_ACC] = acc
    r[..., R_YAW] = yaw
    r[..., R_ROLL] = roll
    r[..., R_PITCH] = pitch
    r[..., R_THRUST] = thrust
    r[..., R_MODE] = mode
    return r


def view_measurement(m: np.ndarray) -> Measurement:
    """Named view (no copy) of a flat measurement."""
    return Measurement(m[..., M_POS], m[..., M_VEL], m[..., M_QUAT], m[..., M_GYRO],
                       m[..., M_ACC], m[..., M_ROTOR], m[..., M_VBAT])


def view_reference(r: np.ndarray) -> Reference:
    """Named view (no copy) of a flat reference."""
    return Reference(r[..., R_POS], r[..., R_VEL], r[..., R_ACC], r[..., R_YAW],
                     r[..., R_ROLL], r[..., R_PITCH], r[..., R_THRUST], r[..., R_MODE])


@runtime_checkable
class Controller(Protocol):
    """What ``simulate()`` (and the mock, the offboard loop) need from a controller."""

    name: str
    rate_hz: float  #: call step() at this rate [Hz]
    output: str  #: OUTPUT_ROTOR_SPEED or OUTPUT_PWM
    n_state: int

    def init(self, batch_shape: tuple[int, ...] = ()) -> np.ndarray:
        """Initial state (*batch_shape, n_state)."""
        ...

    def step(self, state: np.ndarray, meas: np.ndarray,
             ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pure step: (new state, command (..., 4))."""
        ...

    def step_inplace(self, state: np.ndarray, meas: np.ndarray, ref: np.ndarray,
                     u_out: np.ndarray) -> None:
        """Same as step() but overwrites ``state`` and ``u_out`` (C-contiguous float64)."""
        ...

    def log(self, state: np.ndarray) -> dict[str, np.ndarray]:
        """Named internal signals (SI unless the name says otherwise) read from ``state``."""
        ...


class PureStepMixin:
    """``step()`` of the Controller protocol as a pure wrapper over the class's ``step_inplace``."""

    def step(self, state: np.ndarray, meas: np.ndarray,
             ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pure step: (new state, command (..., 4) in the unit named by ``self.output``)."""
        new = np.array(state, dtype=np.float64, copy=True)
        u = np.empty(new.shape[:-1] + (4,))
        self.step_inplace(new, meas, ref, u)  # type: ignore[attr-defined]
        return new, u


def flat2(a: np.ndarray, width: int) -> np.ndarray:
    """(…, width) -> contiguous float64 (n, width) view/copy for the numba kernels."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.shape[-1] != width:
        from cfindi.errors import ConfigError

        raise ConfigError(f"last dimension must be {width}, got shape {a.shape}")
    return a.reshape(-1, width)
