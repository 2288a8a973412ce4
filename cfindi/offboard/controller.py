"""Flight controller on the host: the thesis INDI outer loop at 100 Hz (offboard) or position
setpoints for the firmware's onboard INDI outer loop (onboard), behind the same failsafes.

Each telemetry sample runs one step on the cflib callback thread and pushes the setpoint through
the vehicle's :class:`~cfindi.link.streamer.SetpointStreamer` at once (sample-to-setpoint latency
= decode + outer loop + cflib send, ~0.1 ms compute, no thread hop). The controller is also the
streamer's *producer*: when samples stop, the streamer's fixed-rate thread calls
:meth:`FlightController.produce` every 1.5 periods, which re-sends / runs the stale-telemetry
failsafe (the watchdog stays fed).

* offboard NOMINAL: ``stateEstimate.*`` -> NED (cfindi.frames) -> ThesisOuterLoop (cfindi.control)
  -> tilt/thrust limits -> K_cmd thrust map -> RPYT :class:`AttitudeSetpoint`.
* onboard NOMINAL: :class:`PositionSetpoint` of the reference (firmware INDI tracks it).
* HOVER / LAND (failsafes): position setpoints (hold point, held heading) to the onboard loop;
  STOPPED: stop setpoint; ESTOP: supervisor emergency stop (latched).
* A non-finite outer-loop output (offboard) is never sent: the last valid command is repeated
  for one period, then the failsafe HOVER takes over (docs/link-missions.md, "NaN command").
"""
from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cfindi import frames
from cfindi.fw import link_names as N
from cfindi.link.events import Signal
from cfindi.link.setpoints import AttitudeSetpoint, PositionSetpoint, Setpoint, StopSetpoint
from cfindi.link.state import LinkState
from cfindi.offboard import gcfreeze
from cfindi.offboard.pacing import PacingConfig, PacingState, pacing_step
from cfindi.offboard.reference import ReferenceTrack
from cfindi.offboard.safety import (Mode, SafetyConfig, SafetyInputs, SafetyState,
                                    external_failsafe, land_target,
                                    limit_command, safety_step)
from cfindi.offboard.thrust import ThrustMap

_log = logging.getLogger(__name__)

#: telemetry a flight controller needs (one 22-byte stateEstimateZ block at 100 Hz)
STATE_VARS: tuple[str, ...] = N.POS + N.VEL + N.ACC + N.QUAT


@dataclass(frozen=True)
class NedState:
    """Decoded telemetry: NED position [m], velocity [m/s], kinematic acceleration [m/s^2],
    quaternion [x, y, z, w] body FRD -> NED, ZYX Euler (roll, pitch, yaw) [rad], tilt [rad]."""

    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    quat: np.ndarray
    euler: np.ndarray
    tilt: float


def decode_state(values: dict[str, float]) -> NedState:
    """``stateEstimate.*`` (firmware units) -> :class:`NedState` through cfindi.frames.

    One vector conversion (:func:`cfindi.frames.fw_state_to_ned`) and scalar math: this runs
    once per telemetry sample between the sample's arrival and its setpoint."""
    from cfindi.control.mathutil import quat_to_euler

    v = frames.fw_state_to_ned([values[n] for n in STATE_VARS])
    qx, qy, qz, qw = v[9:13].tolist()
    norm = max(1e-9, math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw))
    qx, qy, qz, qw = qx / norm, qy / norm, qz / norm, qw / norm
    roll, pitch, yaw = quat_to_euler(qx, qy, qz, qw)
    tilt = math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch))))
    return NedState(v[0:3], v[3:6], v[6:9], np.array((qx, qy, qz, qw)),
                    np.array((roll, pitch, yaw)), tilt)


@dataclass(frozen=True)
class LoopMetrics:
    """Offboard loop timing over the recorded window (host clock)."""

    steps: int
    rate_hz: float
    period_p50_ms: float
    jitter_p99_ms: float  #: 99th percentile of |period - median period|
    latency_p50_ms: float  #: sample complete (cflib thread) -> setpoint handed to cflib
    latency_p99_ms: float
    compute_p99_ms: float  #: decode + outer loop + limits
    missed: int  #: periods > 1.5 x nominal
    cf_jitter_p99_ms: float = math.nan  #: same statistic on the Crazyflie log timestamps
    #: (the vehicle's own pacing); loop jitter above it is delivery (OS/UDP/GIL), not the loop
    skipped: int = 0  #: samples that arrived late and were not stepped on (no catch-up burst)
    measured_dt_max_ms: float = math.nan  #: longest Crazyflie time between stepped samples

    def to_dict(self) -> dict:
        return dict(self.__dict__)


class FlightController:
    """One vehicle's host-side controller (both modes), failsafes, and timing metrics.

    Args:
        vehicle: connected :class:`~cfindi.link.vehicle.Vehicle` (its streamer is used).
        stream: telemetry with :data:`STATE_VARS` at ``rate_hz``.
        mode: "offboard" or "onboard".
        reference: the position reference (the mission runner drives it).
        outer: a :class:`cfindi.control.indi_outer.ThesisOuterLoop` at ``rate_hz`` (offboard).
        thrust_map: N -> command (offboard).
        safety: limits and failsafe timing.
        clock: host monotonic clock [s].
    """

    def __init__(self, vehicle, stream, *, mode: str, reference: ReferenceTrack,
                 outer=None, thrust_map: ThrustMap | None = None,
                 safety: SafetyConfig | None = None, rate_hz: float = 100.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if mode not in ("offboard", "onboard"):
            raise ValueError(f"mode must be offboard or onboard, got {mode!r}")
        if mode == "offboard" and (outer is None or thrust_map is None):
            raise ValueError("offboard mode needs an outer loop and a thrust map")
        self.vehicle = vehicle
        self.stream = stream
        self.mode = mode
        self.reference = reference
        self.outer = outer
        self.thrust_map = thrust_map
        self.safety_cfg = safety or SafetyConfig()
        self.period = 1.0 / rate_hz
        self._clock = clock
        self.safety = SafetyState()
        self.on_mode: Signal[Mode] = Signal("flight.on_mode")
        self._estop_req = threading.Event()
        self._step_lock = threading.Lock()
        self._last_seq = -1
        self._state = None if outer is None else outer.init()
        self._out = np.zeros(8)
        self._meas = np.zeros(12)
        self._ref = None
        self._last = None  # last decoded NedState
        self._last_sample_t = -math.inf
        self._t_steps: deque[float] = deque(maxlen=20000)
        self._comp: deque[float] = deque(maxlen=20000)
        self._t_cf: deque[float] = deque(maxlen=20000)
        #: per sample-driven step: (t_cf, t_sample, t_step, t_sent) [s] (see :meth:`timing`)
        self._timing: deque[tuple[float, float, float, float]] = deque(maxlen=20000)
        self.last_command: dict[str, float] = {}
        self._last_valid: AttitudeSetpoint | None = None  #: last finite offboard command
        self._bad_outputs = 0  #: consecutive non-finite outer-loop outputs
        self._link_ok = True
        self.airborne = True
        self.ground_idle = False  # True: on the ground, motors off (StopSetpoint) until takeoff
        #: identification override (mission step ``thrust_steps``): ``f(now, state)`` returns a
        #: level AttitudeSetpoint with a raw thrust command to send instead, or None; the
        #: failsafes above it stay in charge
        self.open_loop: Callable[[float, NedState], Setpoint | None] | None = None
        self._running = False
        #: late scheduling (cfindi.offboard.pacing): late samples skipped, rate monitored,
        #: the failsafe when the offboard rate stays below its limit
        self.pacing_cfg = PacingConfig.for_rate(rate_hz)
        self.pacing = PacingState()
        self._loop_slow = False
        #: host time the newest decoded sample would have arrived on time [s] (its arrival
        #: minus its pacing lag): the data's age counts from here
        self._data_t = -math.inf
        self._dt_max = 0.0
        self.pacing_warnings: list[str] = []

    # -- life cycle -------------------------------------------------------------------------
    def start(self, *, initial_thrust: float | None = None) -> None:
        """Attach as the streamer's producer; samples wake the streamer."""
        from cfindi.control.base import pack_reference

        self._ref = pack_reference(batch_shape=())
        # first calls load the numba kernels (0.3-1 s): do it here, not on cflib's receive
        # thread at the first sample, where it starves the link monitor into "link lost"
        decode_state({n: 0.0 for n in STATE_VARS})
        if self.outer is not None:
            self.outer.step_inplace(self.outer.init(), np.zeros(12), self._ref, np.zeros(8))
            self._state = self.outer.init(thrust=initial_thrust)
        gcfreeze.acquire()  # full GC passes would hold the GIL for tens of ms in flight
        # first: the setpoint goes out before recorders/displays get the sample
        self.stream.on_sample.connect(self._on_sample, first=True)
        self.vehicle.streamer.set_producer(self.produce)
        self._running = True

    def stop(self) -> None:
        """Detach (the streamer keeps the last setpoint until released or replaced)."""
        if self._running:
            gcfreeze.release()
        self._running = False
        self.stream.on_sample.disconnect(self._on_sample)
        if self.vehicle.streamer is not None:
            self.vehicle.streamer.set_producer(None)

    def request_estop(self) -> None:
        """Emergency stop: handled at the next tick AND sent now (never waits)."""
        self._estop_req.set()
        self.vehicle.emergency_stop()

    def request_failsafe(self, reason: str, now: float | None = None) -> bool:
        """Enter the failsafe now, from any thread: HOVER at the estimated position, then LAND,
        or STOPPED on the ground (:func:`cfindi.offboard.safety.external_failsafe`); the next
        step sends its setpoint. False (nothing changes) when a failsafe is already active."""
        with self._step_lock:  # no loop step sees a half-made change
            if self.safety.mode != Mode.NOMINAL:
                return False
            st = self._last
            t = self._clock() if now is None else now
            self.safety = external_failsafe(
                self.safety, t, reason, None if st is None else st.pos,
                math.nan if st is None else float(st.euler[2]), self.ground_idle, self.safety_cfg)
            mode = self.safety.mode
        _log.warning("failsafe: nominal -> %s (%s)", mode.value, reason)
        self.on_mode.emit(mode)
        return True

    def timing(self) -> np.ndarray:
        """(n, 4) array of the sample-driven steps: Crazyflie time of the sample, host time the
        sample was complete, host time the step started, host time the setpoint was handed to
        cflib [s] (host times: ``time.monotonic``, common to every process of the machine)."""
        return np.array(self._timing, dtype=float).reshape(-1, 4)

    def reset_metrics(self) -> None:
        self._timing.clear()
        self._t_steps.clear()
        self._comp.clear()
        self._t_cf.clear()
        self.pacing = PacingState()
        self._dt_max = 0.0

    @property
    def state(self) -> NedState | None:
        return self._last

    # -- callbacks ------------------------------------------------------------------------------
    def _on_sample(self, sample) -> None:
        """cflib thread: one control step and the send, right here (no thread hop; ~0.1 ms of
        numba + one non-blocking UDP send). The streamer thread only covers missing samples."""
        streamer = self.vehicle.streamer
        if streamer is None or not self._running:
            return
        self.pacing, d = pacing_step(self.pacing, sample.t_cf, sample.t_host, self.pacing_cfg,
                                     self._backlog())
        if d.warning:
            self.pacing_warnings.append(d.warning)
            _log.warning("%s", d.warning)
        self._loop_slow = d.slow and self.mode == "offboard" and not self.ground_idle
        self._data_t = sample.t_host - (d.lag if d.lag == d.lag else 0.0)
        if not d.step:  # late: a newer sample is queued behind this one
            return
        if d.dt == d.dt:
            self._dt_max = max(self._dt_max, d.dt)
        t_step = self._clock()
        sp = self.produce(t_step)
        if sp is not None and streamer.push(sp):
            t_sent = self._clock()
            self._timing.append((sample.t_cf, sample.t_host, t_step, t_sent))

    def _backlog(self) -> bool | None:
        """Packets already waiting in the link behind the sample being handled (cflib's
        driver queue; None where it cannot be seen)."""
        try:
            return self.vehicle.cf.link.in_queue.qsize() > 0
        except Exception:  # noqa: BLE001 - no link / a driver without that queue
            return None

    # -- the producer (cflib thread per sample; streamer thread when samples are missing) --
    def produce(self, now: float) -> Setpoint | None:
        """Next setpoint at host time ``now`` [s], or None to keep the held one (thread-safe)."""
        with self._step_lock:
            return self._produce(now)

    def _produce(self, now: float) -> Setpoint | None:
        sample = self.stream.latest()
        seq = self.stream.sequence
        new = sample is not None and seq != self._last_seq
        if new:
            self._last_seq = seq
            self._last = decode_state(sample.values)
            self._last_sample_t = sample.t_host
            self._t_cf.append(sample.t_cf)
        st = self._last
        self._link_ok = self.vehicle.state == LinkState.CONNECTED
        mode = self._advance(now)
        if mode == Mode.ESTOP or mode == Mode.STOPPED:
            return StopSetpoint()
        if mode in (Mode.HOVER, Mode.LAND):
            return self._failsafe_setpoint(now)
        if self.ground_idle:
            return StopSetpoint() if new else None
        if not new:
            return None
        if self.mode == "onboard":
            p, yaw = self.reference.at(now)
            sp = PositionSetpoint((float(p[0]), float(p[1]), float(p[2])), float(yaw))
            self._record(now, sample.t_host, sp)
        else:
            sp = self._offboard_step(now, st, sample.t_host)
        override = self.open_loop
        if override is not None:  # the outer loop above still ran (its filters stay current)
            sp = override(now, st) or sp
        return sp

    def _data_age(self, now: float) -> float:
        """Age of the newest data [s]: since that sample should have arrived (a queue in cflib
        makes data old even when it is decoded now)."""
        return now - (self._data_t if self._data_t > -math.inf else self._last_sample_t)

    def _advance(self, now: float, *, command_ok: bool = True) -> Mode:
        """One step of the failsafe state machine on what is known at ``now``; reports a mode
        change (``on_mode``, log) and sends the supervisor e-stop on ESTOP."""
        st = self._last
        ref = None if self.ground_idle else self.reference.at(now)[0]
        prev = self.safety.mode
        self.safety = safety_step(self.safety, SafetyInputs(
            now=now, pos=None if st is None else st.pos, tilt=math.nan if st is None else st.tilt,
            telemetry_age=self._data_age(now), link_ok=self._link_ok,
            estop=self._estop_req.is_set(), vel=None if st is None else st.vel,
            yaw=math.nan if st is None else float(st.euler[2]), ref=ref,
            command_ok=command_ok, on_ground=self.ground_idle, loop_slow=self._loop_slow),
            self.safety_cfg)
        mode = self.safety.mode
        if mode != prev:
            _log.warning("failsafe: %s -> %s (%s)", prev.value, mode.value, self.safety.reason)
            self.on_mode.emit(mode)
            if mode == Mode.ESTOP:
                self.vehicle.emergency_stop()
        return mode

    def _failsafe_setpoint(self, now: float) -> PositionSetpoint:
        """HOVER / LAND: the onboard position loop holds the hold point at the held heading."""
        return PositionSetpoint(land_target(self.safety, now, self.safety_cfg),
                                self.safety.hold_yaw)

    def _offboard_step(self, now: float, st: NedState, t_sample: float) -> Setpoint:
        from cfindi.control.base import R_POS, R_YAW

        t0 = time.perf_counter()
        p, yaw = self.reference.at(now)
        self._ref[R_POS] = p
        self._ref[R_YAW] = yaw
        m = self._meas
        m[0:3], m[3:6], m[6:9], m[9:12] = st.pos, st.vel, st.acc, st.euler
        self.outer.step_inplace(self._state, m, self._ref, self._out)
        roll, pitch, _yaw_ref, thrust = (float(v) for v in self._out[0:4])
        limited = limit_command(roll, pitch, thrust, self.safety_cfg)
        if limited is None:  # NaN/inf out of the outer loop: never sent
            return self._bad_output(now, t_sample, (roll, pitch, thrust))
        self._bad_outputs = 0
        roll, pitch, thrust = limited
        # the RPYT yaw field is a rate, which the firmware INDI discards (its rate-mode yaw
        # reference collapses to ~0, firmware-indi.md 1.2): heading is not commandable in
        # offboard mode, so nothing is sent there (refused upstream, see offboard_heading_error)
        sp = AttitudeSetpoint(roll, pitch, 0.0, self.thrust_map.to_cmd(thrust))
        self._comp.append(time.perf_counter() - t0)
        self.last_command = {"roll": roll, "pitch": pitch, "thrust": thrust,
                             "thrust_cmd": float(sp.thrust_cmd)}
        self._last_valid = sp
        self._record(now, t_sample, sp)
        return sp

    def _bad_output(self, now: float, t_sample: float, out: tuple[float, float, float]) -> Setpoint:
        """A non-finite outer-loop output: re-send the last valid command for one period, then
        hand over to the failsafe (HOVER: the onboard position loop holds the stopping point)."""
        self._bad_outputs += 1
        if self._bad_outputs == 1 and self._last_valid is not None:
            _log.warning("offboard: non-finite command %s: holding the last valid one", out)
            self._record(now, t_sample, self._last_valid)
            return self._last_valid
        mode = self._advance(now, command_ok=False)
        if mode in (Mode.ESTOP, Mode.STOPPED):
            return StopSetpoint()
        return self._failsafe_setpoint(now)

    def _record(self, now: float, t_sample: float, sp: Setpoint) -> None:
        self._t_steps.append(now)

    # -- metrics ----------------------------------------------------------------------------
    def metrics(self) -> LoopMetrics:
        t = np.array(self._t_steps)
        tm = self.timing()
        lat = (tm[:, 3] - tm[:, 1]) * 1e3  # sample complete -> setpoint handed to cflib
        comp = np.array(self._comp) * 1e3
        if len(t) < 3:
            nan = math.nan
            return LoopMetrics(len(t), nan, nan, nan, nan, nan, nan, 0)
        dt = np.diff(t) * 1e3
        med = float(np.median(dt))
        pct = (lambda a, q: float(np.percentile(a, q)) if len(a) else math.nan)
        dcf = np.diff(np.array(self._t_cf)) * 1e3
        cf_j = pct(np.abs(dcf - np.median(dcf)), 99) if len(dcf) > 2 else math.nan
        return LoopMetrics(
            steps=len(t), rate_hz=(len(t) - 1) / float(t[-1] - t[0]), period_p50_ms=med,
            jitter_p99_ms=pct(np.abs(dt - med), 99), latency_p50_ms=pct(lat, 50),
            latency_p99_ms=pct(lat, 99), compute_p99_ms=pct(comp, 99),
            missed=int(np.count_nonzero(dt > 1.5 * self.period * 1e3)), cf_jitter_p99_ms=cf_j,
            skipped=self.pacing.skipped, measured_dt_max_ms=self._dt_max * 1e3)
