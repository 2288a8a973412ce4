"""`cfindi bench gui`: live-plot redraw rate and UI-thread blocking under 12 curves at 100 Hz.

A feeder thread pushes ``--gui-curves`` synthetic variables at ``--gui-rate`` Hz into the GUI's
telemetry store (as the link's cflib thread does); the real plots panel of the main window shows
them (4 curves per plot) and redraws on its ``QTimer``. Measured on the UI thread:

* frames actually painted per second, per plot (paint events on each plot's viewport);
* the longest gap between ticks of a 5 ms heartbeat ``QTimer`` (wall clock: the longest time the
  UI could not react, whatever the cause), and the UI thread's own CPU time inside that gap
  (``time.thread_time``: the part our code was busy). On this 2-vCPU VM the hypervisor pauses
  a virtual CPU for up to ~200 ms without the guest seeing it (cfindi/bench/stalls.py), so the UI
  thread is pinned to one CPU during the measurement and a probe per CPU marks those pauses; each
  gap is also given minus the part of it the UI CPU's probe saw paused ("excluding machine
  stalls"). An idle baseline (same window, no data) is measured in the same run too;
* the duration of each redraw tick;
* the age of the newest sample shown when a frame is painted.

Targets (docs/gui.md): >= 30 fps with 12 curves at 100 Hz, UI thread never blocked > 50 ms.
"""
from __future__ import annotations

import argparse
import math
import os
import threading
import time

import numpy as np

from cfindi.bench.stalls import cpus, overlap_time, read_report, start_probe


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of this benchmark (all prefixed ``--gui-``)."""
    parser.add_argument("--gui-duration", type=float, default=None,
                        help="gui bench: seconds to run (default 10, 3 with --quick)")
    parser.add_argument("--gui-curves", type=int, default=12, help="gui bench: number of curves")
    parser.add_argument("--gui-rate", type=float, default=100.0, help="gui bench: samples/s per curve")
    parser.add_argument("--gui-fps", type=float, default=40.0,
                        help="gui bench: redraw timer rate (the GUI default, 40 Hz)")
    parser.add_argument("--gui-window", type=float, default=10.0, help="gui bench: plot window [s]")
    parser.add_argument("--gui-source", choices=("synthetic", "mock"), default="synthetic",
                        help="gui bench: data from a feeder thread, or real telemetry of the "
                             "embedded mock through cflib (12 firmware variables at 100 Hz)")


#: the 12 firmware variables plotted with --gui-source mock
MOCK_VARS: tuple[str, ...] = ("gyro.x", "gyro.y", "gyro.z", "acc.x", "acc.y", "acc.z",
                              "stateEstimate.x", "stateEstimate.y", "stateEstimate.z",
                              "stateEstimate.roll", "stateEstimate.pitch", "stateEstimate.yaw")


def _pct(a: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(a), q)) if a else float("nan")


class _Feeder(threading.Thread):
    """Pushes ``n`` sinusoid+noise channels at ``rate`` Hz into the store (seeded)."""

    def __init__(self, store, names: list[str], rate: float) -> None:
        super().__init__(daemon=True, name="bench-gui-feeder")
        self.store, self.names, self.period = store, names, 1.0 / rate
        self.stop_event = threading.Event()
        self.pushed = 0
        self.t0 = time.monotonic()

    def run(self) -> None:
        rng = np.random.default_rng(0)
        freqs = 0.2 + 0.1 * np.arange(len(self.names))
        k = 0
        while not self.stop_event.is_set():
            t = k * self.period
            vals = np.sin(2 * math.pi * freqs * t) + 0.05 * rng.standard_normal(len(self.names))
            self.store.push(t, dict(zip(self.names, vals)))
            self.pushed += 1
            k += 1
            delay = self.t0 + k * self.period - time.monotonic()
            if delay > 0:
                self.stop_event.wait(delay)  # pacing, not synchronisation




class _MockSource:
    """Real telemetry: embedded mock (a child process, the GUI's default) -> cflib/UDP -> link
    stream -> bridge -> store, as in the GUI."""

    def __init__(self, win, names: list[str], rate: float) -> None:
        self.win, self.names, self.rate = win, names, rate
        self.mock = self.session = None
        self.t0 = time.monotonic()
        self._v0 = 0

    def start(self) -> None:
        from cfindi.mock import MockProcess
        from cfindi.ui.session import Session

        self.mock = MockProcess(controller=3)
        self.session = Session(self.mock.uri, self.win.ctx.bridge, cache_dir=False).open(5.0)
        self.win.ctx.session = self.session
        self.session.subscribe(self.names, self.rate)
        store = self.win.ctx.store
        deadline = time.monotonic() + 3.0
        while store.version(self.names[0]) == 0 and time.monotonic() < deadline:
            time.sleep(0.01)  # setup only (before the measurement): first sample in
        self.t0 = self.win.ctx.bridge.t0_host or time.monotonic()
        self._v0 = store.version(self.names[0])

    @property
    def pushed(self) -> int:
        return self.win.ctx.store.version(self.names[0]) - self._v0

    def stop(self) -> None:
        self.win.ctx.session = None
        if self.session is not None:
            self.session.close()
        if self.mock is not None:
            self.mock.stop()


def run(args: argparse.Namespace) -> dict:
    """Run the benchmark and return its figures (see module docstring)."""
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    import pyqtgraph as pg
    from PySide6 import QtCore

    from cfindi.ui.main_window import MainWindow

    duration = args.gui_duration or (3.0 if getattr(args, "quick", False) else 10.0)
    n_curves = int(args.gui_curves)
    app = pg.mkQApp()
    win = MainWindow(fps=args.gui_fps)
    win.resize(1600, 1000)
    win.show()
    source = getattr(args, "gui_source", "synthetic")
    names = (list(MOCK_VARS[:n_curves]) if source == "mock" else
             [f"bench.v{i:02d}" for i in range(n_curves)])
    panel = win.plots_panel
    panel.window.setValue(args.gui_window)
    while panel.plots:
        panel.remove_last_plot()
    per_plot = 3
    for i in range(0, n_curves, per_plot):
        panel.add_plot(names[i:i + per_plot], title=f"bench {i // per_plot + 1}")
    app.processEvents()

    paints: dict[int, list[float]] = {i: [] for i in range(len(panel.plots))}
    ages: list[float] = []
    feeder = (_MockSource(win, names, args.gui_rate) if source == "mock"
              else _Feeder(win.ctx.store, names, args.gui_rate))

    class _PaintCounter(QtCore.QObject):
        def __init__(self, idx: int, plot) -> None:
            super().__init__()
            self.idx, self.plot = idx, plot

        def eventFilter(self, obj, ev):  # noqa: N802 - Qt API
            if ev.type() == QtCore.QEvent.Type.Paint:
                now = time.monotonic()
                paints[self.idx].append(now)
                shown = self.plot.shown_data(self.plot.channels[0])[0]
                if len(shown):
                    ages.append(now - feeder.t0 - shown[-1])
            return False

    counters = []
    for i, p in enumerate(panel.plots):
        c = _PaintCounter(i, p)
        p.plot.viewport().installEventFilter(c)
        counters.append(c)

    tick_ms: list[float] = []
    refresher = win.ctx.refresher
    orig_tick = refresher.tick

    def timed_tick() -> None:
        t = time.perf_counter()
        orig_tick()
        tick_ms.append(1e3 * (time.perf_counter() - t))

    refresher.timer.timeout.disconnect(orig_tick)
    refresher.timer.timeout.connect(timed_tick)

    beats: list[tuple[float, float]] = []
    heart = QtCore.QTimer()
    heart.setTimerType(QtCore.Qt.TimerType.PreciseTimer)
    heart.setInterval(5)
    heart.timeout.connect(lambda: beats.append((time.monotonic(), time.thread_time())))

    # Idle baseline: same window and timers, no data flowing.
    heart.start()
    loop = QtCore.QEventLoop()
    QtCore.QTimer.singleShot(int(1000 * min(1.0, duration)), loop.quit)
    loop.exec()
    heart.stop()
    base = np.asarray(beats)
    base_gaps = np.diff(base[:, 0]) * 1e3 if len(base) > 1 else np.zeros(1)
    beats.clear()

    warmup = 0.5
    load_before = os.getloadavg()[0]
    if source == "mock":
        feeder.start()  # connect + subscribe before the clock starts
    cpu_list = cpus()
    ui_cpu = cpu_list[-1]
    affinity = os.sched_getaffinity(0) if ui_cpu >= 0 else None
    if affinity is not None:
        os.sched_setaffinity(0, {ui_cpu})  # this (the UI) thread only: stalls of its CPU
    probe = start_probe(duration + warmup + 0.5, cpu_list=cpu_list)
    t_start = time.monotonic()
    if source != "mock":
        feeder.t0 = t_start
        feeder.start()
    heart.start()
    loop = QtCore.QEventLoop()
    QtCore.QTimer.singleShot(int(1000 * (duration + warmup)), loop.quit)
    loop.exec()
    heart.stop()
    t_end = time.monotonic()
    pushed = feeder.pushed
    if source == "mock":
        feeder.stop()
    else:
        feeder.stop_event.set()
        feeder.join(2.0)

    t_cut = t_start + warmup
    fps = []
    for ts in paints.values():
        ts = [t for t in ts if t >= t_cut]
        fps.append(len(ts) / max(t_end - t_cut, 1e-9))
    b = np.asarray(beats).reshape(-1, 2)
    b = b[b[:, 0] >= t_cut]
    gaps_ms = (np.diff(b[:, 0]) * 1e3).tolist() if len(b) > 1 else []
    busy_ms = (np.diff(b[:, 1]) * 1e3).tolist() if len(b) > 1 else []
    if affinity is not None:
        os.sched_setaffinity(0, affinity)
    machine = read_report(probe)
    stalls = machine.by_cpu.get(ui_cpu, machine.stalls)
    # each heartbeat gap minus the part the UI CPU was paused by the host
    own_gaps = [1e3 * ((g1 - g0) - overlap_time(g0, g1, stalls))
                for g0, g1 in zip(b[:-1, 0], b[1:, 0])]
    big = [(b[i, 0], b[i + 1, 0]) for i in range(len(b) - 1) if b[i + 1, 0] - b[i, 0] > 0.05]
    machine_big = [g for g in big if overlap_time(g[0], g[1], stalls) > 0.0]
    own = [g for g in own_gaps if g > 50.0]
    win.close()
    app.processEvents()
    fps_min = min(fps) if fps else 0.0
    block_max = max(gaps_ms) if gaps_ms else float("nan")
    busy_max = max(busy_ms) if busy_ms else float("nan")
    return {
        "curves": n_curves,
        "plots": len(paints),
        "rate_hz_per_curve": args.gui_rate,
        "source": source,
        "samples_per_s_achieved": pushed / max(t_end - t_start, 1e-9) * n_curves,
        "duration_s": round(t_end - t_cut, 3),
        "redraw_timer_fps": args.gui_fps,
        "fps_painted_min_plot": round(fps_min, 2),
        "fps_painted_mean": round(float(np.mean(fps)) if fps else 0.0, 2),
        "target_fps": 30.0,
        "ui_block_max_ms": round(block_max, 2),
        "ui_heartbeat_gap_p99_ms": round(_pct(gaps_ms, 99), 2),
        "ui_block_max_ms_idle_baseline": round(float(base_gaps.max()), 2),
        "ui_busy_max_ms": round(busy_max, 2),
        "ui_busy_p99_ms": round(_pct(busy_ms, 99), 2),
        "gaps_over_50ms": len(big),
        "gaps_over_50ms_during_machine_stall": len(machine_big),
        "gaps_over_50ms_at": [{"t_s": round(g0 - t_start, 3), "ms": round(1e3 * (g1 - g0), 1),
                               "paused_ms": round(1e3 * overlap_time(g0, g1, stalls), 1)}
                              for g0, g1 in big],
        "ui_block_max_ms_excluding_machine_stalls": round(max(own_gaps), 2) if own_gaps else None,
        "ui_block_p99_ms_excluding_machine_stalls": round(_pct(own_gaps, 99), 2),
        "ui_cpu": ui_cpu,
        "machine_stalls": machine.summary(),
        "machine_stalls_on_ui_cpu": len(stalls),
        "target_ui_block_max_ms": 50.0,
        "ui_thread_cpu_share": round((b[-1, 1] - b[0, 1]) / max(b[-1, 0] - b[0, 0], 1e-9), 3)
        if len(b) > 1 else None,
        "redraw_tick_ms_p50": round(_pct(tick_ms, 50), 3),
        "redraw_tick_ms_p99": round(_pct(tick_ms, 99), 3),
        "redraw_tick_ms_max": round(max(tick_ms), 3) if tick_ms else None,
        "data_age_at_paint_ms_p50": round(1e3 * _pct(ages, 50), 2),
        "data_age_at_paint_ms_p99": round(1e3 * _pct(ages, 99), 2),
        "qpa_platform": app.platformName(),
        "load_avg_1min_before_after": [round(load_before, 2), round(os.getloadavg()[0], 2)],
        "pass": bool(fps_min >= 30.0 and not own),
        "note": "2 vCPUs shared with other work; offscreen platform renders into a raster "
                "backing store (no GPU, no compositor). Machine stalls: host pauses of the UI "
                "thread's CPU seen by a per-CPU probe (see module docstring).",
    }
