"""Flight recorder: telemetry samples -> the project's crash-safe flight log (cfindi.logs) and
in-memory arrays for the pass/fail criteria.

The ``on_sample`` callback (cflib thread) only evaluates the reference and enqueues; a writer
thread drains the queue into :class:`cfindi.logs.LogWriter` (which flushes/fsyncs), so a slow
disk never stalls the link (:class:`cfindi.logs.recorder.QueuedLogRecorder`). Columns: the telemetry's firmware names (firmware units) plus host
columns ``host.*`` (reference NED [m], failsafe mode code, commanded attitude [rad] / thrust [N]).
"""
from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import numpy as np

from cfindi import frames
from cfindi.fw import link_names as N
from cfindi.logs.meta import LogMeta
from cfindi.logs.recorder import QueuedLogRecorder, stream_blocks
from cfindi.logs.writer import LogWriter
from cfindi.offboard.safety import Mode

HOST_COLUMNS = ("host.t", "host.ref_n", "host.ref_e", "host.ref_d", "host.mode",
                "host.cmd_roll", "host.cmd_pitch", "host.cmd_thrust")
MODE_CODE = {Mode.NOMINAL: 0, Mode.HOVER: 1, Mode.LAND: 2, Mode.STOPPED: 3, Mode.ESTOP: 4}


class FlightRecorder(QueuedLogRecorder):
    """Records one vehicle's flight.

    Args:
        path: CSV path of the flight log (sidecar JSON next to it), or None for memory only.
        stream: the telemetry stream (``stateEstimate.*`` and optionally ``sim.*``).
        controller: the :class:`~cfindi.offboard.controller.FlightController` (reference, mode).
        meta: sidecar metadata.
        extra: a second stream whose samples are written as their own rows.
        keep_arrays: keep the rows :meth:`arrays` returns in memory (~216 B/sample; a mission's
            criteria need them, an open-ended interactive flight only writes the log).
    """

    def __init__(self, path: str | Path | None, stream, controller, meta: LogMeta,
                 extra=None, *, keep_arrays: bool = True) -> None:
        self.extra = extra
        self.keep_arrays = keep_arrays
        self.ctrl = controller
        self.names = list(stream.names) + ([n for n in extra.names if n not in stream.names]
                                           if extra is not None else [])
        self.has_truth = all(n in self.names for n in N.SIM_POS)
        meta.blocks = stream_blocks(stream, extra)
        writer = None if path is None else LogWriter(path, self.names + list(HOST_COLUMNS), meta)
        self._rows: list[np.ndarray] = []  # t_cf, t_host, pos(3), ref(3), truth(3), mode
        self._lock = threading.Lock()
        super().__init__(stream, writer, "cfindi-recorder")
        stream.on_sample.connect(self._on_sample)
        if extra is not None:
            extra.on_sample.connect(self._on_extra)

    def _on_extra(self, s) -> None:  # cflib thread
        self._q.put((s,))

    def _on_sample(self, s) -> None:  # cflib thread: no I/O here
        ref, _ = self.ctrl.reference.at(s.t_host)
        cmd = self.ctrl.last_command
        self._q.put((s, ref.copy(), MODE_CODE[self.ctrl.safety.mode], cmd.get("roll", np.nan),
                     cmd.get("pitch", np.nan), cmd.get("thrust", np.nan)))

    def _write(self, item: tuple) -> None:
        if len(item) == 1:  # extra variables: their own rows (merged by time in the writer)
            if self.writer is not None:
                self.writer.append(item[0].t_cf, item[0].values)
            return
        s, ref, mode, roll, pitch, thrust = item
        v = s.values
        pos = frames.enu_to_ned([v[n] for n in N.POS])
        truth = frames.enu_to_ned([v[n] for n in N.SIM_POS]) if self.has_truth else np.full(3, np.nan)
        if self.keep_arrays:
            with self._lock:
                self._rows.append(np.r_[s.t_cf, s.t_host, pos, ref, truth, mode])
        if self.writer is not None:
            row: dict[str, Any] = dict(v)
            row.update({"host.t": s.t_host, "host.ref_n": ref[0], "host.ref_e": ref[1],
                        "host.ref_d": ref[2], "host.mode": mode, "host.cmd_roll": roll,
                        "host.cmd_pitch": pitch, "host.cmd_thrust": thrust})
            self.writer.append(s.t_cf, row)

    def arrays(self) -> dict[str, np.ndarray]:
        """Recorded data so far: t_cf, t_host (N,), pos, ref, truth (N, 3) NED, mode (N,);
        includes every sample delivered before the call (the writer thread is synced first:
        a lockstep flight outruns it)."""
        self.sync()
        with self._lock:
            a = np.array(self._rows) if self._rows else np.empty((0, 12))
        return {"t_cf": a[:, 0], "t_host": a[:, 1], "pos": a[:, 2:5], "ref": a[:, 5:8],
                "truth": a[:, 8:11], "mode": a[:, 11]}

    def close(self) -> Path | None:
        """Stop, drain and finalise the log (sidecar complete: true)."""
        self.stream.on_sample.disconnect(self._on_sample)
        if self.extra is not None:
            self.extra.on_sample.disconnect(self._on_extra)
        return self._finish()
