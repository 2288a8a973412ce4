"""Telemetry: subscribe to firmware log variables by name, get aligned time-stamped samples.

``vehicle.telemetry.subscribe(names, rate_hz)`` plans the log blocks (:mod:`cfindi.link.planner`,
compact ``stateEstimateZ.*`` where available), creates and starts them through cflib's ``Log``
(``LogConfig``), decodes each packet back to the requested names (in the requested variables'
firmware units), aligns blocks on the Crazyflie timestamp (:mod:`cfindi.link.align`), and delivers
:class:`Sample` objects to a bounded :class:`~cfindi.link.ring.RingBuffer` and to the stream's
``on_sample`` signal (emitted on cflib's receive thread: subscribers must not block).
"""
from __future__ import annotations

import logging
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from cflib.crazyflie.log import LogConfig

from cfindi.errors import ConfigError, LinkError, LinkTimeout
from cfindi.link.align import BlockAligner, TimestampUnwrapper
from cfindi.link.events import Signal
from cfindi.link.planner import TelemetryPlan, plan_blocks
from cfindi.link.ring import RingBuffer

if TYPE_CHECKING:
    from cfindi.link.owner import CfOwner

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Sample:
    """One aligned telemetry frame.

    Attributes:
        t_cf: Crazyflie time [s] (unwrapped 24-bit ms log timestamp; newest block of the frame).
        t_host: the vehicle's clock [s] when the frame was complete (``time.monotonic`` for a
            :class:`~cfindi.clock.WallClock`, sim time against a lockstep mock).
        values: requested firmware name -> value, in that variable's firmware unit.
    """

    t_cf: float
    t_host: float
    values: dict[str, float]

    def __getitem__(self, name: str) -> float:
        return self.values[name]


class TelemetryStream:
    """A running subscription: ring buffer, latest sample, ``on_sample`` signal, statistics."""

    def __init__(self, telemetry: Telemetry, plan: TelemetryPlan, buffer_len: int, name: str) -> None:
        self.name = name
        self.plan = plan
        self.names: tuple[str, ...] = plan.names
        self.buffer = RingBuffer(buffer_len, plan.names)
        self.on_sample: Signal[Sample] = Signal(f"{name}.on_sample")
        self._tel = telemetry
        self._configs: list[LogConfig] = []
        period_s = plan.blocks[0].period_ms / 1000.0
        self._aligner = BlockAligner(len(plan.blocks), tolerance_s=0.5 * period_s, horizon_s=4 * period_s)
        self._latest: Sample | None = None
        self._new = threading.Condition()
        self._seq = 0
        self.errors: list[str] = []
        self.running = False

    # -- cflib thread -------------------------------------------------------------------------
    def _on_block(self, index: int, timestamp: int, data: dict, _conf: object) -> None:
        t = self._tel.unwrap(timestamp)
        out = self._aligner.push(index, t, self.plan.decode(data))
        if out is None:
            return
        t_frame, merged = out
        now = getattr(self._tel._vehicle, "clock", time.monotonic)()
        sample = Sample(t_frame, now, merged)
        with self._new:
            self._latest = sample
            self._seq += 1
            self._new.notify_all()
        self.on_sample.emit(sample)  # first: a control loop's setpoint goes out before the copy
        self.buffer.append(t_frame, now, [merged.get(n, np.nan) for n in self.names])

    def _on_error(self, conf: LogConfig, msg: str) -> None:
        self.errors.append(f"{conf.name}: {msg}")
        _log.warning("log block %s error: %s", conf.name, msg)

    # -- user API -----------------------------------------------------------------------------
    def latest(self) -> Sample | None:
        """Newest sample (None before the first)."""
        return self._latest

    @property
    def sequence(self) -> int:
        """Number of samples delivered so far."""
        return self._seq

    def wait_next(self, after: int, timeout: float) -> Sample | None:
        """Block until sample number > ``after`` exists (or timeout); returns the latest or None."""
        with self._new:
            if not self._new.wait_for(lambda: self._seq > after, timeout):
                return None
            return self._latest

    @property
    def dropped_frames(self) -> int:
        """Incomplete multi-block frames dropped by the aligner."""
        return self._aligner.dropped

    def stop(self) -> None:
        """Stop and delete the log blocks (no error if the link is already gone)."""
        self._tel._remove(self)


class Telemetry:
    """Per-vehicle telemetry manager (owned by :class:`cfindi.link.vehicle.Vehicle`)."""

    def __init__(self, vehicle: CfOwner) -> None:
        self._vehicle = vehicle
        self._streams: list[TelemetryStream] = []
        self._lock = threading.Lock()
        self.unwrap = TimestampUnwrapper()
        self._count = 0

    def toc(self) -> dict[str, str]:
        """Log TOC of the connected vehicle: name -> cflib ctype."""
        cf = self._vehicle.require_cf()
        return {f"{g}.{n}": el.ctype for g, els in cf.log.toc.toc.items() for n, el in els.items()}

    def plan(self, names: Sequence[str], rate_hz: float, *, prefer_compact: bool = True) -> TelemetryPlan:
        """Plan (without starting) a subscription against the connected vehicle's TOC."""
        from cfindi.link.compact import SUBSTITUTIONS

        with self._lock:
            in_use = sum(len(s.plan.blocks) for s in self._streams)
            nvars = sum(s.plan.n_variables for s in self._streams)
        return plan_blocks(names, self.toc(), rate_hz=rate_hz, substitutions=SUBSTITUTIONS,
                           prefer_compact=prefer_compact, blocks_in_use=in_use, variables_in_use=nvars)

    def subscribe(self, names: Sequence[str], rate_hz: float = 100.0, *, buffer_len: int = 6000,
                  prefer_compact: bool = True, name: str | None = None,
                  timeout: float = 2.0) -> TelemetryStream:
        """Start streaming ``names`` at ``rate_hz``; returns once every block has started.

        Raises:
            ConfigError: unknown variable, rate > 100 Hz, or the firmware block/variable limits.
            LinkTimeout: the vehicle did not acknowledge the blocks within ``timeout`` [s].
        """
        plan = self.plan(names, rate_hz, prefer_compact=prefer_compact)
        self._count += 1
        stream = TelemetryStream(self, plan, buffer_len, name or f"tel{self._count}")
        self._start(stream, timeout)
        with self._lock:
            self._streams.append(stream)
        return stream

    def streams(self) -> list[TelemetryStream]:
        with self._lock:
            return list(self._streams)

    # -- internals ----------------------------------------------------------------------------
    def _start(self, stream: TelemetryStream, timeout: float) -> None:
        cf = self._vehicle.require_cf()
        started = [threading.Event() for _ in stream.plan.blocks]
        stream._configs = []
        for k, block in enumerate(stream.plan.blocks):
            conf = LogConfig(name=f"{stream.name}-{block.name}", period_in_ms=block.period_ms)
            for var, ctype in block.variables:
                conf.add_variable(var, ctype)
            try:
                cf.log.add_config(conf)
            except (KeyError, AttributeError) as exc:
                raise ConfigError(f"cannot create log block {conf.name}: {exc}") from exc
            if conf.cf is None:  # cflib returns silently when the link is already gone
                raise LinkError(f"{self._vehicle.name}: link lost while creating log block "
                                f"{conf.name}")
            conf.data_received_cb.add_callback(
                lambda ts, data, c, _k=k: stream._on_block(_k, ts, data, c))
            conf.error_cb.add_callback(stream._on_error)
            conf.started_cb.add_callback(
                lambda c, on, _e=started[k]: _e.set() if on else None)
            stream._configs.append(conf)
        for conf in stream._configs:
            conf.start()
        deadline = time.monotonic() + timeout
        for conf, ev in zip(stream._configs, started):
            if not ev.wait(max(0.0, deadline - time.monotonic())):
                raise LinkTimeout(f"log block {conf.name} not started within {timeout:.1f} s "
                                  f"(errors: {stream.errors or 'none'})")
        stream.running = True

    def _remove(self, stream: TelemetryStream) -> None:
        with self._lock:
            if stream in self._streams:
                self._streams.remove(stream)
        stream.running = False
        if self._vehicle.cf is None or self._vehicle.cf.link is None:
            return
        for conf in stream._configs:
            try:
                conf.stop()
                conf.delete()
            except Exception as exc:  # noqa: BLE001 - link may be going down; nothing to undo
                _log.debug("log block %s stop failed: %s", conf.name, exc)

    def restart_all(self, timeout: float = 2.0) -> None:
        """Re-create every stream after a reconnect (the firmware resets logging on connect)."""
        self.unwrap = TimestampUnwrapper()
        for stream in self.streams():
            try:
                self._start(stream, timeout)
            except LinkError as exc:
                stream.errors.append(f"restart failed: {exc}")
