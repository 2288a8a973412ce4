"""Missions under injected link faults (mock's fault injection), both flight modes, measured.

Two kinds of flight, each on a fresh mock in its own process (:class:`MockHost`; the vehicle's
truth is sampled there at 100 Hz, independent of the faulty link):

* **degraded**: arm, take off to 0.5 m, then hover windows of ``window_s`` each: ``clean``
  (reference), ``loss20`` (20 % loss both ways), ``latency20`` (20 ms ± 10 ms: latency 10 ms +
  uniform jitter 0..20 ms on every datagram to the ground station), ``loss20+latency20``;
  faults are cleared before the landing. Per window: max / RMS truth deviation from the hover
  point, telemetry samples received per second, setpoints the vehicle accepted.
* **abort**: take off, then ``silence1s`` (the link dead both ways for 1 s) or ``permanent``
  (100 % loss both ways, never cleared). Measured: failsafe detection delay, the vehicle's own
  watchdog (level-out and lock times after the last setpoint), the touchdown speed, and that the
  ground station ends with nothing left running (threads joined, sockets closed).
"""
from __future__ import annotations

import math
import threading
import time
from typing import Any

import numpy as np

from cfindi.reliability.mockhost import MockHost, watchdog_times
from cfindi.reliability.runtime import socket_fds, thread_names, wait_threads_gone

#: fault settings of the degraded-link windows (mock FaultConfig fields)
WINDOWS: dict[str, dict[str, float]] = {
    "clean": {},
    "loss20": {"loss_in": 0.2, "loss_out": 0.2},
    "latency20": {"latency_ms": 10.0, "jitter_ms": 20.0},
    "loss20+latency20": {"loss_in": 0.2, "loss_out": 0.2, "latency_ms": 10.0, "jitter_ms": 20.0},
}
CLEAR = {"loss_in": 0.0, "loss_out": 0.0, "latency_ms": 0.0, "jitter_ms": 0.0}
ABORT_CASES = ("silence1s", "permanent")
HOVER_LIMIT_M = 0.10  #: docs/reliability.md: offboard hover within 10 cm under loss + latency


def _mission(mode: str, windows: list[str], window_s: float, abort: bool) -> Any:
    from cfindi.mission.spec import mission_from_dict

    hold = 1.0 if abort else 3.0  # the degraded flight settles before its clean window
    steps: list[dict] = [{"type": "arm"},
                         {"type": "takeoff", "height": 0.5, "duration": 1.5, "hold": hold}]
    for w in windows:
        steps.append({"type": "hover", "label": f"fault:{w}", "duration": window_s})
    if abort:
        steps.append({"type": "hover", "label": "fault:abort", "duration": 8.0})
    steps.append({"type": "land", "duration": 1.5})
    return mission_from_dict({"mission": {"name": f"faults_{mode}", "mode": mode},
                              "steps": steps}, source="reliability-faults")


def _fly(host: MockHost, mission: Any, on_step, out_dir=None) -> tuple[Any, list[dict]]:
    from cfindi.mission.runner import MissionRunner

    runner = MissionRunner(mission, uri=host.uri, out_dir=out_dir)

    def progress(p) -> None:
        if p.kind == "start" and p.title.startswith("fault:"):
            on_step(p.title[6:], runner)
        elif p.kind == "start" and p.title.endswith("land"):
            on_step(None, runner)

    runner.progress.connect(progress)
    host.request("trace_start", period=0.01)
    rep = runner.run()
    return rep, runner


def _window_stats(trace: list[dict], t0: float, t1: float, target) -> dict:
    sel = [s for s in trace if t0 <= s["t"] <= t1]
    if not sel:
        return {"samples": 0}
    p = np.array([s["pos"] for s in sel])
    err = np.linalg.norm(p - np.asarray(target), axis=1)
    return {"truth_samples": len(sel), "max_dev_m": float(err.max()),
            "rms_dev_m": float(np.sqrt(np.mean(err ** 2))),
            "max_setpoint_age_ms": float(max(s["setpoint_age_ms"] or 0.0 for s in sel)),
            "level_out_seen": any(s["sup"] == "WARNING_LEVEL_OUT" for s in sel)}


def run_degraded(mode: str, window_s: float = 3.0, seed: int = 1, out_dir=None) -> dict:
    """Fly the degraded-link windows in ``mode``; returns per-window numbers."""
    marks: list[tuple[str | None, float, tuple]] = []
    with MockHost(seed=seed) as host:
        def on_step(name, runner) -> None:
            if name is None:
                host.faults(**CLEAR)
            else:
                host.faults(**{**CLEAR, **WINDOWS[name]})
            target = tuple(runner.flight.reference.target()) if runner.flight else (0, 0, -0.5)
            marks.append((name, time.monotonic(), target))

        rep, runner = _fly(host, _mission(mode, list(WINDOWS), window_s, False), on_step, out_dir)
        trace = host.request("trace", timeout=30)
        stats = host.request("stats")
        arrays = runner.flight.recorder.arrays() if runner.flight else None
    out: dict = {"mode": mode, "status": rep.status, "reason": rep.reason, "windows": {},
                 "loop": rep.loop, "failsafe_events": [list(e) for e in rep.failsafe_events],
                 "mock_handler_errors": len(stats["errors"]),
                 "mock_dropped_in": stats["dropped_in"], "mock_dropped_out": stats["dropped_out"]}
    for i, (name, t0, target) in enumerate(marks):
        if name is None:
            continue
        t1 = marks[i + 1][1] if i + 1 < len(marks) else t0 + window_s
        w = _window_stats(trace, t0, t1, target)
        w["faults"] = WINDOWS[name]
        if arrays is not None and len(arrays["t_host"]):
            n = int(np.count_nonzero((arrays["t_host"] >= t0) & (arrays["t_host"] < t1)))
            w["telemetry_samples_per_s"] = n / max(t1 - t0, 1e-9)
        out["windows"][name] = w
    return out


def run_abort(mode: str, case: str, seed: int = 1) -> dict:
    """Fly until a 1 s silence or a permanent loss; measure how the flight ends."""
    if case not in ABORT_CASES:
        raise ValueError(f"case must be one of {ABORT_CASES}")
    threads0, socks0 = thread_names(), socket_fds()
    inject: list[float] = []
    with MockHost(seed=seed) as host:
        def on_step(name, runner) -> None:
            if name != "abort":
                return
            # the fault starts between this instant and the mock's reply: timing from here is
            # the conservative bound (a slow pipe round trip cannot hide a failsafe before it)
            inject.append(time.monotonic())
            if case == "silence1s":
                host.request("silent", s=1.0)
            else:
                host.faults(loss_in=1.0, loss_out=1.0)

        t_start = time.monotonic()
        rep, runner = _fly(host, _mission(mode, [], 0.0, True), on_step)
        t_end = time.monotonic()
        # the vehicle on its own: wait (bounded) until its motors are off
        deadline = time.monotonic() + 8.0
        final = host.state()
        while time.monotonic() < deadline and (any(final["pwm"]) or final["pos"][2] < -0.02):
            threading.Event().wait(0.05)
            final = host.state()
        threading.Event().wait(0.3)  # the trace samples every 10 ms: let it see the touchdown
        trace = host.request("trace", timeout=30)
    leaked = wait_threads_gone(threads0, timeout=5.0)
    socks_left = sorted(socket_fds() - socks0)
    ti = inject[0] if inject else math.nan
    after = [s for s in trace if s["t"] >= ti]
    # the vehicle's watchdog runs on its own (sim) clock: measure it there, so a stalled mock
    # process (its clock catches up afterwards) does not distort the figures
    sim_i = after[0]["sim_t"] if after else math.nan
    wd = watchdog_times(after)
    last_sp = wd["last_setpoint"]
    t_ground = next((s["sim_t"] for s in after if s["pos"][2] > -0.03), math.nan)  # within 3 cm
    vz_touch = max((s["vel"][2] for s in after if s["sim_t"] <= t_ground + 0.02), default=math.nan)
    fs = [e for e in rep.failsafe_events if e[0] >= ti] if inject else []
    return {
        "mode": mode, "case": case, "status": rep.status, "reason": rep.reason,
        "mission_wall_s": t_end - t_start,
        "failsafe_events": [[round(e[0] - ti, 3), e[1], e[2]] for e in fs],
        "detect_s": (fs[0][0] - ti) if fs else None,
        "last_setpoint_after_inject_s": last_sp - sim_i,
        "level_out_after_last_setpoint_s": wd["level_out"] - last_sp,
        "motors_off_after_last_setpoint_s": wd["motors_off"] - last_sp,
        "locked_after_last_setpoint_s": wd["locked"] - last_sp,
        "touchdown_after_inject_s": t_ground - sim_i,
        "touchdown_speed_m_s": vz_touch,
        "final": {k: final[k] for k in ("pos", "pwm", "sup", "locked")},
        "threads_left": leaked, "sockets_left": len(socks_left),
    }
