"""Queued stream recorder: samples from another thread reach the log, events are mapped onto the
Crazyflie clock, a bad sample is kept as an error (not raised), close drains and finalises."""
from __future__ import annotations

import json
import threading
from types import SimpleNamespace

import numpy as np

from cfindi.link.events import Signal
from cfindi.link.planner import BlockPlan
from cfindi.link.telemetry import Sample
from cfindi.logs import LogMeta, read_log, sidecar_path
from cfindi.logs.recorder import StreamRecorder


class _Stream:
    """The part of cfindi.link.TelemetryStream a recorder uses (real Signal and Sample)."""

    def __init__(self) -> None:
        self.plan = SimpleNamespace(blocks=[
            BlockPlan("imu", 2, (("gyro.x", "float"), ("acc.z", "float")))])
        self.names = ("gyro.x", "acc.z")
        self.on_sample: Signal[Sample] = Signal("test.on_sample")
        self._latest: Sample | None = None

    def emit(self, s: Sample) -> None:
        self._latest = s
        self.on_sample.emit(s)

    def latest(self) -> Sample | None:
        return self._latest


def test_samples_from_a_link_thread_events_and_close(tmp_path):
    stream = _Stream()
    rec = StreamRecorder(tmp_path / "r.csv", stream, LogMeta(source="test"))
    t_cf = 10.0 + 0.002 * np.arange(500)  # Crazyflie clock [s]
    offset = 100.0  # host clock = Crazyflie clock + 100 s

    def link_thread() -> None:
        for k, t in enumerate(t_cf):
            stream.emit(Sample(float(t), float(t) + offset, {"gyro.x": float(k), "acc.z": 1.0}))

    th = threading.Thread(target=link_thread)
    th.start()
    th.join(timeout=10.0)
    rec.event(t_cf[-1] + offset - 0.5, "mass_attach", mass_kg=0.005)  # 0.5 s before the last
    stream.emit(Sample(11.5, 111.5, {"gyro.x": "not a number", "acc.z": 1.0}))
    path = rec.close()
    assert not rec._thread.is_alive() and len(stream.on_sample) == 0
    assert rec.rows == 500 and len(rec.errors) == 1 and "non-numeric" in rec.errors[0]
    log = read_log(path)
    np.testing.assert_allclose(log.time, t_cf, atol=1e-9)
    np.testing.assert_allclose(log["gyro.x"], np.arange(500.0))
    (ev,) = log.events("mass_attach")
    assert abs(ev["t"] - (t_cf[-1] - 0.5)) < 1e-9 and ev["mass_kg"] == 0.005
    side = json.loads(sidecar_path(path).read_text())
    assert side["complete"] is True
    assert log.meta.blocks[0].name == "imu" and log.meta.blocks[0].variables == ("gyro.x", "acc.z")
