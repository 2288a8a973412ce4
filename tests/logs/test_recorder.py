"""Queued stream recorder: samples from another thread reach the log, events are mapped onto the
Crazyflie clock, a bad sample is kept as an error (not raised), close drains and finalises."""
from __future__ import annotations

import json
import threading
import time
from types import SimpleNamespace

import numpy as np

from cfindi.link.events import Signal
from cfindi.link.planner import BlockPlan
from cfindi.link.telemetry import Sample
from cfindi.logs import LogMeta, read_log, sidecar_path
from cfindi.logs.recorder import StreamRecorder
from cfindi.mission.recorder import FlightRecorder
from cfindi.offboard.safety import Mode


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


def test_events_are_written_by_the_writer_thread_and_a_failing_item_does_not_stop_it(tmp_path):
    stream = _Stream()
    stream.names = ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z")
    ctrl = SimpleNamespace(reference=SimpleNamespace(at=lambda t: (np.zeros(3), None)),
                           last_command={}, safety=SimpleNamespace(mode=Mode.NOMINAL))
    rec = FlightRecorder(tmp_path / "f.csv", stream, ctrl, LogMeta(source="test"),
                         keep_arrays=False)
    caller = threading.current_thread()
    writers: list[threading.Thread] = []
    add_event = rec.writer.add_event
    rec.writer.add_event = lambda *a, **k: (writers.append(threading.current_thread()),
                                            add_event(*a, **k))
    pos = {"stateEstimate.x": 0.0, "stateEstimate.y": 0.0, "stateEstimate.z": 0.5}
    stream.emit(Sample(1.0, 101.0, pos))
    rec.event(101.0, "failsafe", mode="hover", reason="link lost")  # e.g. from the link thread
    stream.emit(Sample(1.01, 101.01, {"stateEstimate.x": 0.0}))  # a broken row: KeyError
    stream.emit(Sample(1.02, 101.02, pos))
    stream.emit(Sample(3.0, 103.0, pos))  # past the writer's reorder window: 1.0, 1.02 written
    deadline = time.monotonic() + 30.0  # a deadline, not a pace
    while rec.writer.n_samples < 2 and time.monotonic() < deadline:  # the writer thread's work
        time.sleep(0.01)
    assert rec.writer.n_samples == 2 and rec._thread.is_alive()  # it survived the broken row
    log = read_log(rec.close())
    assert writers and caller not in writers  # the sidecar was rewritten off the caller thread
    assert log.events("failsafe")[0]["reason"] == "link lost"
    np.testing.assert_allclose(log.time, [1.0, 1.02, 3.0])  # rows after the broken one are there
    assert rec.arrays()["t_cf"].size == 0  # keep_arrays=False: nothing held in memory


def test_flight_arrays_include_every_sample_delivered_before_the_call(tmp_path):
    """Regression (found by the lockstep demo test: 'no telemetry in this step'): criteria read
    the arrays right after a step, while the writer thread could still hold its samples."""
    stream = _Stream()
    stream.names = ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z")
    ctrl = SimpleNamespace(reference=SimpleNamespace(at=lambda t: (np.zeros(3), None)),
                           last_command={}, safety=SimpleNamespace(mode=Mode.NOMINAL))
    rec = FlightRecorder(None, stream, ctrl, LogMeta(source="test"))
    slow = rec._write
    gate = threading.Event()

    def write(item):  # a writer thread that is behind (as under load / in lockstep)
        gate.wait(0.01)
        slow(item)

    rec._write = write
    pos = {"stateEstimate.x": 0.0, "stateEstimate.y": 0.0, "stateEstimate.z": 0.5}
    for k in range(50):
        stream.emit(Sample(1.0 + 0.01 * k, 101.0 + 0.01 * k, pos))
    a = rec.arrays()
    assert len(a["t_host"]) == 50 and a["t_host"][-1] == 101.49
    rec.close()
