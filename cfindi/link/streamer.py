"""Fixed-rate setpoint streaming: ONE thread per vehicle (cflib ``_SetPointThread`` pattern).

The thread sends the held setpoint at ``rate_hz`` so the firmware's setpoint watchdog (500 ms
level-out, 2000 ms motors off) never fires by accident. A *producer* (the offboard controller)
can be attached: it runs on this thread whenever :meth:`SetpointStreamer.wake` is called (new
telemetry: lowest latency) or when the resend deadline passes (1.5 periods without a new sample),
and returns the next setpoint or None (keep the held one).

* Entering RPYT from idle sends one zero-thrust RPYT first (the firmware's thrust unlock).
* :meth:`release` stops streaming and sends ``notify_setpoint_stop`` so the high-level commander
  can take over.
* :meth:`emergency_stop` latches: it sends the supervisor emergency stop and a stop setpoint from
  the calling thread at once (never waits for this thread), then this thread keeps sending stop
  setpoints; nothing else is sent afterwards.
All conversion from SI/NED to cflib units happens in :mod:`cfindi.frames`.
"""
from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cfindi.link.events import Signal
from cfindi.link.setpoints import AttitudeSetpoint, PositionSetpoint, Setpoint, StopSetpoint

if TYPE_CHECKING:
    from cfindi.link.vehicle import Vehicle

_log = logging.getLogger(__name__)
Producer = Callable[[float], Setpoint | None]


@dataclass(frozen=True)
class StreamStats:
    """Send statistics over the last ``window`` sends: rate [Hz], period jitter [s], counts."""

    sent: int
    rate_hz: float
    jitter_p99_s: float
    jitter_max_s: float
    producer_errors: int
    resends: int

    def to_dict(self) -> dict:
        return dict(self.__dict__)


class SetpointStreamer:
    """Stream setpoints to one vehicle at a fixed rate.

    Args:
        vehicle: the connected :class:`~cfindi.link.vehicle.Vehicle`.
        rate_hz: resend rate when no producer drives the timing [Hz].
        clock: monotonic clock [s] (injectable for tests).
    """

    def __init__(self, vehicle: Vehicle, rate_hz: float = 100.0, *,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if not 1.0 <= rate_hz <= 500.0:
            raise ValueError("setpoint rate must be within 1..500 Hz")
        self._vehicle = vehicle
        self.period = 1.0 / rate_hz
        self._clock = clock
        self._lock = threading.Lock()
        self._send_lock = threading.Lock()  # serialises transmits of push() and the thread
        self._last_send = clock()
        self._wake = threading.Event()
        self._closed = threading.Event()
        self._held: Setpoint | None = None
        self._held_t = 0.0
        self._streaming = False
        self._last_kind: type | None = None
        self._producer: Producer | None = None
        self._estop = False
        self._unlock_override: bool | None = None
        self._send_times: deque[float] = deque(maxlen=2000)
        self._sent = 0
        self._resends = 0
        self._producer_errors = 0
        self.on_sent: Signal[Setpoint] = Signal("streamer.on_sent")
        self._thread = threading.Thread(target=self._run, name="cfindi-setpoints", daemon=True)
        self._thread.start()

    # -- public API (any thread) --------------------------------------------------------------
    @property
    def streaming(self) -> bool:
        """True while setpoints are being sent (False when idle / released to the HL commander)."""
        return self._streaming

    @property
    def estopped(self) -> bool:
        return self._estop

    @property
    def held(self) -> Setpoint | None:
        return self._held

    def send(self, setpoint: Setpoint, *, unlock: bool | None = None) -> None:
        """Hold ``setpoint`` and stream it from now on (sent within one period).

        Args:
            unlock: send a zero-thrust RPYT before the first attitude setpoint. None = only when
                coming from idle/stop (on the ground); pass False when switching to RPYT while the
                vehicle flies on the high-level commander.
        """
        if self._estop:
            return
        with self._lock:
            if isinstance(setpoint, AttitudeSetpoint) and unlock is not None:
                self._unlock_override = bool(unlock)
            self._held = setpoint
            self._held_t = self._clock()
            self._streaming = True
        self._wake.set()

    def set_producer(self, producer: Producer | None) -> None:
        """Attach (or detach with None) a producer called on the streamer thread."""
        with self._lock:
            self._producer = producer
            if producer is not None:
                self._streaming = True
        self._wake.set()

    def wake(self) -> None:
        """Run a tick now (non-blocking; call from a telemetry callback)."""
        self._wake.set()

    def release(self, remain_valid_ms: int = 0) -> None:
        """Stop streaming and hand over to the high-level commander (``notify_setpoint_stop``)."""
        with self._lock:
            was = self._streaming
            self._streaming = False
            self._producer = None
            self._held = None
            self._last_kind = None
        if was and not self._estop:
            cf = self._vehicle.cf
            if cf is not None and cf.link is not None:
                cf.commander.send_notify_setpoint_stop(int(remain_valid_ms))

    def emergency_stop(self) -> None:
        """Latch the emergency stop: motors off now, then stop setpoints only."""
        with self._lock:
            self._estop = True
            self._producer = None
            self._held = StopSetpoint()
            self._streaming = True
        cf = self._vehicle.cf
        if cf is not None and cf.link is not None:
            try:
                cf.supervisor.send_emergency_stop()
                cf.commander.send_stop_setpoint()
            except Exception as exc:  # noqa: BLE001 - the link may be dying; the latch stays
                _log.warning("emergency stop send failed: %s", exc)
        self._wake.set()

    def clear_estop(self) -> None:
        """Unlatch (only for a new flight on the ground; the firmware still needs a reboot)."""
        with self._lock:
            self._estop = False
            self._held = None
            self._streaming = False
            self._last_kind = StopSetpoint

    def stats(self) -> StreamStats:
        """Rate and jitter of the recent sends."""
        t = np.array(self._send_times)
        if len(t) < 3:
            return StreamStats(self._sent, 0.0, float("nan"), float("nan"), self._producer_errors,
                               self._resends)
        dt = np.diff(t)
        med = float(np.median(dt))
        dev = np.abs(dt - med)
        return StreamStats(self._sent, 1.0 / float(np.mean(dt)), float(np.percentile(dev, 99)),
                           float(dev.max()), self._producer_errors, self._resends)

    def reset_stats(self) -> None:
        self._send_times.clear()

    def close(self) -> None:
        """Stop the thread (does not send anything)."""
        self._closed.set()
        self._wake.set()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=1.0)

    def push(self, setpoint: Setpoint) -> bool:
        """Send ``setpoint`` NOW from the calling thread and hold it (lowest latency: the
        offboard loop calls this from the telemetry callback). The thread then only re-sends it
        if no newer one arrives within 1.5 periods. Returns False if not sent (estop/no link)."""
        if self._estop:
            return False
        with self._send_lock:
            with self._lock:
                unlock = self._take_unlock(setpoint)
                self._held = setpoint
                self._held_t = self._clock()
                self._streaming = True
            sent = self._transmit(setpoint, unlock)
            self._last_send = self._clock()
        return sent

    def _take_unlock(self, sp: Setpoint) -> bool:
        """(lock held) whether a zero-thrust RPYT must precede ``sp``."""
        if not isinstance(sp, AttitudeSetpoint) or self._last_kind is AttitudeSetpoint:
            return False
        if self._unlock_override is not None:
            unlock, self._unlock_override = self._unlock_override, None
            return unlock
        return self._last_kind in (None, StopSetpoint)

    # -- streamer thread ----------------------------------------------------------------------
    def _run(self) -> None:
        self._last_send = self._clock()
        while not self._closed.is_set():
            with self._lock:
                producer = self._producer
            slack = self.period * (1.5 if producer is not None else 1.0)
            woken = self._wake.wait(max(0.0, self._last_send + slack - self._clock()))
            self._wake.clear()
            if self._closed.is_set():
                break
            now = self._clock()
            if not woken and now - self._last_send < slack - 1e-4:
                # push() sent in the meantime: nothing is due. Do not call the producer here —
                # it would contend for the controller's lock with the telemetry thread.
                continue
            fresh = None
            if producer is not None and not self._estop:
                try:
                    fresh = producer(now)
                except Exception:  # noqa: BLE001 - keep streaming the held setpoint
                    self._producer_errors += 1
                    _log.exception("setpoint producer raised")
            with self._send_lock:
                now = self._clock()
                with self._lock:
                    if fresh is not None and not self._estop:
                        self._held = fresh
                        self._held_t = now
                    sp, streaming = self._held, self._streaming
                due = now - self._last_send >= slack - 1e-4
                if not streaming or sp is None or (fresh is None and not due):
                    if not streaming:
                        self._last_send = now
                    continue
                with self._lock:  # only when it goes out: a skipped tick must not eat the unlock
                    unlock = self._take_unlock(sp)
                if fresh is None:
                    self._resends += 1
                self._transmit(sp, unlock)
                self._last_send = now

    def _transmit(self, sp: Setpoint, unlock: bool) -> bool:
        from cfindi import frames

        cf = self._vehicle.cf
        if cf is None or cf.link is None:
            return False
        try:
            if isinstance(sp, AttitudeSetpoint):
                if unlock:
                    cf.commander.send_setpoint(0.0, 0.0, 0.0, 0)
                roll_deg, pitch_deg, yawrate_deg = (float(v) for v in frames.ned_to_cflib_rpyt(
                    sp.roll, sp.pitch, sp.yaw_rate))
                cf.commander.send_setpoint(roll_deg, pitch_deg, yawrate_deg, int(sp.thrust_cmd))
            elif isinstance(sp, PositionSetpoint):
                x, y, z, yaw_deg = frames.ned_position_setpoint_to_cflib(sp.pos, sp.yaw)
                cf.commander.send_position_setpoint(x, y, z, yaw_deg)
            else:
                cf.commander.send_stop_setpoint()
        except Exception as exc:  # noqa: BLE001 - link down mid-send: the monitor reports it
            _log.debug("setpoint send failed: %s", exc)
            return False
        self._last_kind = type(sp)
        self._sent += 1
        self._send_times.append(self._clock())
        self.on_sent.emit(sp)
        return True
