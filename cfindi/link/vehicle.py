"""The Vehicle: one Crazyflie (real or mock) behind one interface, on cflib.

Typical use (any thread except cflib's callback threads)::

    from cfindi.link import Vehicle
    with Vehicle("udp://127.0.0.1:19850") as v:          # connect(timeout=10) on enter
        v.state_changed.connect(lambda s: print(s))       # LinkState, emitted on a link thread
        tel = v.telemetry.subscribe(["stateEstimate.x", "stateEstimate.z"], rate_hz=100)
        v.params.set("ctrlINDI.g1_p", 0.0066)             # typed, read back
        v.arm(); v.takeoff(0.5, 2.0); v.go_to((0.5, 0, -0.5), 0.0, 2.0); v.land(2.0)
        v.emergency_stop()                                # always available, latches

cflib has no connect timeout over UDP (a silent port waits forever); :meth:`Vehicle.connect`
waits on ``fully_connected`` with a deadline, closes the link and raises
:class:`~cfindi.errors.LinkTimeout`. A monitor thread declares the link LOST when no packet has
arrived for ``loss_timeout`` seconds (cflib pings every 100 ms and the vehicle streams logs, so a
live link is never that quiet), which detects a dead vehicle in < 0.5 s.
"""
from __future__ import annotations

import logging
import os
import threading
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
from cflib.crazyflie import Crazyflie

from cfindi.errors import LinkError, LinkTimeout
from cfindi.link.backend import init_drivers, scheme_of
from cfindi.link.cflib_compat import (
    defer_link_errors,
    release_param_fetchers,
    silence_commander,
    wake_udp_threads_for_close,
)
from cfindi.link.commands import VehicleCommands
from cfindi.link.events import Signal
from cfindi.link.params import ParamClient
from cfindi.link.state import LinkState, LinkStats
from cfindi.link.streamer import SetpointStreamer
from cfindi.link.telemetry import Telemetry

_log = logging.getLogger(__name__)


def _close_in_background(cf: Crazyflie, *, silent: bool) -> threading.Event:
    """``cf.close_link()`` on a daemon thread (it joins cflib's receive thread: up to ~1.5 s, or
    forever on a peer that vanished mid-close); the returned event is set when it returned.
    Stops the ping thread first (else it may join itself on the link error). ``silent``: a
    discarded link whose commander must not send cflib's closing zero setpoint; its
    extended-type fetcher is released afterwards."""
    done = threading.Event()

    def _close() -> None:
        try:
            cf.link_statistics.stop()
            if silent:
                silence_commander(cf)
            wake_udp_threads_for_close(cf)
            cf.close_link()
            if silent:
                release_param_fetchers(cf)
        except Exception as exc:  # noqa: BLE001 - the link may be half gone already
            _log.debug("close_link: %s", exc)
        finally:
            done.set()

    name = "cfindi-abort-connect" if silent else "cfindi-close-link"
    threading.Thread(target=_close, name=name, daemon=True).start()
    return done


def default_cache_dir() -> Path:
    """TOC cache directory (``$CFINDI_CACHE`` or ``~/.cache/cfindi/toc``)."""
    base = os.environ.get("CFINDI_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "cfindi")
    return Path(base) / "toc"


class Vehicle(VehicleCommands):
    """One Crazyflie link with telemetry, parameters, setpoint streaming and commands.

    Args:
        uri: ``udp://HOST:PORT`` (mock), ``radio://0/80/2M/E7E7E7E7E7`` or ``usb://0``.
        cache_dir: cflib read/write TOC cache (keyed by TOC CRC); None = :func:`default_cache_dir`,
            False = no cache.
        loss_timeout: silence [s] after which the link is declared lost (default 0.35 s).
        setpoint_rate_hz: rate of the setpoint streamer [Hz].
        name: label used in logs and by multi-vehicle code.
        clock: the ground station's :class:`~cfindi.clock.Clock` (telemetry time stamps, the
            setpoint streamer, the link monitor); a :class:`~cfindi.clock.LockstepClock` is
            attached to the link on connect and drives a lockstep mock (docs/lockstep.md).
    """

    def __init__(self, uri: str, *, cache_dir: str | Path | None | bool = None,
                 loss_timeout: float = 0.35, setpoint_rate_hz: float = 100.0,
                 name: str | None = None, clock: Any = None) -> None:
        from cfindi.clock import as_clock

        scheme_of(uri)  # validate early
        self.clock = as_clock(clock)
        self.uri = uri
        self.name = name or uri
        if cache_dir is False:
            self._cache: str | None = None
        else:
            path = Path(cache_dir) if cache_dir else default_cache_dir()
            path.mkdir(parents=True, exist_ok=True)
            self._cache = str(path)
        self.loss_timeout = float(loss_timeout)
        self._setpoint_rate = setpoint_rate_hz
        self.cf: Crazyflie | None = None
        self._state = LinkState.DISCONNECTED
        self._state_lock = threading.Lock()
        #: LinkState changes (emitted on cflib or monitor threads; must not block)
        self.state_changed: Signal[LinkState] = Signal("vehicle.state_changed")
        #: link lost, with a reason string (emitted once per loss)
        self.link_lost: Signal[str] = Signal("vehicle.link_lost")
        self.telemetry = Telemetry(self)
        self.params = ParamClient(self)
        self.streamer: SetpointStreamer | None = None
        self._connected_ev = threading.Event()
        self._failed_msg: str | None = None
        self._rx = 0
        self._tx = 0
        self._last_rx = 0.0
        self._rx_times: deque[float] = deque(maxlen=4000)
        self._tx_times: deque[float] = deque(maxlen=4000)
        self._link_quality: float | None = None
        self._connect_time = float("nan")
        self._losses = 0
        self._monitor: threading.Thread | None = None
        self._monitor_stop = threading.Event()

    # -- state ------------------------------------------------------------------------------
    @property
    def state(self) -> LinkState:
        return self._state

    @property
    def connected(self) -> bool:
        return self._state == LinkState.CONNECTED

    def _set_state(self, state: LinkState) -> None:
        with self._state_lock:
            if state == self._state:
                return
            self._state = state
        self.state_changed.emit(state)

    def require_cf(self) -> Crazyflie:
        """The cflib ``Crazyflie`` of a connected link; raises LinkError otherwise."""
        if self.cf is None or self._state != LinkState.CONNECTED:
            raise LinkError(f"{self.name}: not connected (state {self._state.value})")
        return self.cf

    # -- connect / close ----------------------------------------------------------------------
    def connect(self, timeout: float = 10.0) -> Vehicle:
        """Open the link and wait until the TOCs and all parameter values are in.

        Raises:
            LinkTimeout: nothing (or not everything) answered within ``timeout`` [s].
            LinkError: the driver refused the URI or the vehicle refused the connection.
        """
        if self._state == LinkState.CONNECTED:
            return self
        init_drivers()
        if self.cf is None:
            self.cf = Crazyflie(rw_cache=self._cache)
            self._wire(self.cf)
        self._connected_ev.clear()
        self._failed_msg = None
        self._set_state(LinkState.CONNECTING)
        t0 = time.monotonic()
        self.cf.open_link(self.uri)
        if not self._connected_ev.wait(timeout):
            self._abort_connect()
            raise LinkTimeout(f"{self.uri}: no complete answer within {timeout:.1f} s "
                              "(vehicle off, wrong address, or mock not running?)")
        if self._failed_msg is not None:
            msg = self._failed_msg.splitlines()[0] if self._failed_msg else "unknown error"
            self._abort_connect()
            raise LinkError(f"{self.uri}: connection failed: {msg}")
        self._connect_time = time.monotonic() - t0
        self._last_rx = self.clock()
        if getattr(self.clock, "lockstep", False):
            self.clock.attach(self.cf)
        self._set_state(LinkState.CONNECTED)
        if self.streamer is None:
            self.streamer = SetpointStreamer(self, self._setpoint_rate, clock=self.clock)
        self._start_monitor()
        return self

    def _abort_connect(self, state: LinkState = LinkState.DISCONNECTED) -> None:
        # cflib's close_link joins its receive thread (up to ~1.5 s): do it in the background on
        # a discarded Crazyflie so a timeout returns on time; the next connect makes a new one.
        cf, self.cf = self.cf, None
        if getattr(self.clock, "lockstep", False):
            self.clock.detach()
        if cf is not None:
            # close_link() first sends a zero RPYT setpoint: from a discarded link it can reach
            # the vehicle once the radio recovers and cut the motors mid-air
            _close_in_background(cf, silent=True)
        self._set_state(state)

    def reconnect(self, timeout: float = 10.0, *, attempt_timeout: float = 1.5) -> Vehicle:
        """Close (if needed) and connect again, retrying every ``attempt_timeout`` [s] until
        ``timeout`` [s] (over UDP cflib never retransmits: one lost handshake packet stalls an
        attempt for good, so attempts are bounded). Restarts every telemetry stream.

        Raises:
            LinkTimeout: no attempt succeeded within ``timeout``.
        """
        self._stop_monitor()
        if self.cf is not None:
            self._abort_connect()
        self._set_state(LinkState.DISCONNECTED)
        deadline = time.monotonic() + timeout
        last: Exception | None = None
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise LinkTimeout(f"{self.uri}: reconnect failed within {timeout:.1f} s ({last})")
            try:
                self.connect(min(attempt_timeout, left))
                break
            except LinkError as exc:
                last = exc
                threading.Event().wait(0.1)  # back-off: a refused port fails immediately
        self.telemetry.restart_all()
        return self

    def close(self, timeout: float = 3.0) -> None:
        """Stop streaming (no handover), close the link and the threads. Idempotent.

        Returns within about ``timeout`` [s] even when cflib's ``close_link`` does not (it joins
        its receive thread, which can wait forever on a peer that vanished mid-close): the link
        is then abandoned to a daemon thread, with a warning.
        """
        self._stop_monitor()
        if self.streamer is not None:
            self.streamer.close()
            self.streamer = None
        for s in self.telemetry.streams():
            s.stop()
        cf = self.cf
        if cf is not None and cf.link is not None:
            # (a lockstep clock keeps ticking meanwhile: its packets end cflib's receive wait)
            if not _close_in_background(cf, silent=False).wait(timeout):
                _log.warning("%s: cflib close_link did not return within %.1f s; link abandoned",
                             self.uri, timeout)
                release_param_fetchers(cf)
        if getattr(self.clock, "lockstep", False):
            self.clock.detach()
        self._set_state(LinkState.CLOSED)

    def __enter__(self) -> Vehicle:
        if self._state != LinkState.CONNECTED:
            self.connect()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # -- cflib callbacks (cflib threads) ------------------------------------------------------
    def _wire(self, cf: Crazyflie) -> None:
        defer_link_errors(cf)
        cf.fully_connected.add_callback(lambda uri: self._connected_ev.set())
        cf.connection_failed.add_callback(self._on_failed)
        cf.connection_lost.add_callback(lambda uri, msg: self._on_lost(f"cflib: {msg}"))
        cf.packet_received.add_callback(self._on_rx)
        cf.packet_sent.add_callback(self._on_tx)
        cf.link_statistics.link_quality_updated.add_callback(self._on_quality)

    def _on_failed(self, uri: str, msg: str) -> None:
        self._failed_msg = str(msg)
        self._connected_ev.set()

    def _on_rx(self, _pk: object) -> None:
        now = self.clock()
        self._last_rx = now
        self._rx += 1
        self._rx_times.append(now)

    def _on_tx(self, _pk: object) -> None:
        self._tx += 1
        self._tx_times.append(self.clock())

    def _on_quality(self, q: float) -> None:
        self._link_quality = float(q)

    def _on_lost(self, reason: str) -> None:
        with self._state_lock:
            if self._state != LinkState.CONNECTED:
                return
        self._losses += 1
        self._set_state(LinkState.LOST)
        self._monitor_stop.set()
        self._abort_connect(LinkState.LOST)  # discard the dead cflib object; reconnect() reopens
        self.link_lost.emit(reason)

    # -- monitor ------------------------------------------------------------------------------
    def _start_monitor(self) -> None:
        self._monitor_stop.clear()
        self._monitor = threading.Thread(target=self._monitor_run, name="cfindi-link-monitor",
                                         daemon=True)
        self._monitor.start()

    def _stop_monitor(self) -> None:
        self._monitor_stop.set()
        if self._monitor is not None and self._monitor is not threading.current_thread():
            self._monitor.join(timeout=1.0)
        self._monitor = None

    def _monitor_run(self) -> None:
        poll = min(0.05, self.loss_timeout / 4)
        while not self._monitor_stop.wait(poll):
            if self._state != LinkState.CONNECTED:
                continue
            silent = self.clock() - self._last_rx
            if silent > self.loss_timeout:
                self._on_lost(f"no packet for {silent * 1000:.0f} ms")
                return

    # -- statistics -----------------------------------------------------------------------------
    def stats(self) -> LinkStats:
        """Current link statistics."""
        now = self.clock()

        def rate(times: deque[float]) -> float:
            arr = np.fromiter(times, float, len(times))
            return float(np.count_nonzero(arr > now - 1.0))

        lat = float("nan")
        if self.cf is not None and self._state == LinkState.CONNECTED:
            lat = float(self.cf.link_statistics.latency.latency) or float("nan")
        return LinkStats(self.uri, self._state, self._rx, self._tx, rate(self._rx_times),
                         rate(self._tx_times), now - self._last_rx if self._last_rx else float("nan"),
                         lat, self._link_quality, self._connect_time, self._losses)
