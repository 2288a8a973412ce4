"""A mock Crazyflie in a separate process, controlled through a JSON-lines pipe.

The ground station under test talks to it over real UDP with cflib; the test observes and
controls the vehicle through the child's stdin/stdout (one JSON object per line), so the
observation never disturbs the link under test and survives the ground station being killed.

Child (``python -m cfindi.reliability.mockhost [--seed S] [--controller C]``) prints
``{"uri": ..., "pid": ...}`` then answers one reply line per request line:

* ``{"cmd": "state"}`` -> the vehicle now (see :func:`_snapshot`);
* ``{"cmd": "trace_start", "period": 0.01}`` / ``{"cmd": "trace"}`` -> snapshots every period
  [s] of wall time (sampled on the mock's loop thread), returned and cleared by ``trace``;
* ``{"cmd": "faults", "loss_in": 0.2, ...}`` (:class:`cfindi.mock.faults.FaultConfig` fields),
  ``{"cmd": "silent", "s": 1.0}``;
* ``{"cmd": "log_sends_start"}`` / ``{"cmd": "log_sends"}`` -> ``[[block, timestamp_ms,
  t_send], ...]`` of every log packet since the start (:meth:`cfindi.mock.server.MockServer.record_log_sends`);
* ``{"cmd": "stats"}`` -> packets in/out, faults' drop counters, handler errors, RSS, threads;
* ``{"cmd": "quit"}``.

Parent: :class:`MockHost` (context manager) spawns the child and wraps the requests.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import threading
import time
from typing import Any

from cfindi.dynamics.rotations import quat_to_euler
from cfindi.errors import LinkError


def _snapshot(m: Any) -> dict:
    """Vehicle state on the loop thread: wall time (CLOCK_MONOTONIC, comparable across
    processes) [s], sim time [s], NED position/velocity [m, m/s], roll/pitch [deg] (ZYX of the
    body->NED quaternion), PWM, supervisor state name, watchdog mode, setpoint age [ms]."""
    v = m.core.vehicle
    x = v.x[0]
    roll, pitch, _ = (math.degrees(a) for a in quat_to_euler(x[6:10]))
    now = v.now_ms()
    age = v.commander.age_ms(now)
    return {"t": time.monotonic(), "sim_t": now / 1e3, "pos": [float(a) for a in x[0:3]],
            "vel": [float(a) for a in x[3:6]], "roll": roll, "pitch": pitch,
            "pwm": [int(p) for p in v.pwm], "sup": v.supervisor.state.name,
            "sup_since_t": v.supervisor.since_ms / 1e3,
            "sup_mode": v.sup_mode, "locked": bool(v.supervisor.is_locked),
            "setpoint_age_ms": None if not math.isfinite(age) else float(age)}


def watchdog_times(after: list[dict]) -> dict[str, float]:
    """When the vehicle's own watchdog acted, on its (sim) clock [s], from trace snapshots taken
    after the ground station went silent: the last setpoint it got, level-out, motors off and
    locked. Supervisor states are timed by their transition (``sup_since_t``), not by the
    snapshot that first saw them, so a late snapshot (a paused mock process) does not shift them.
    """
    def first(pred: Any, exact: Any = None) -> float:
        s = next((s for s in after if pred(s)), None)
        if s is None:
            return math.nan
        return s["sup_since_t"] if exact is not None and exact(s) else s["sim_t"]

    level = lambda s: s["sup"] == "WARNING_LEVEL_OUT"  # noqa: E731
    locked = lambda s: s["sup"] == "LOCKED"  # noqa: E731 - the transition that cut the motors
    return {
        "last_setpoint": max((s["sim_t"] - (s["setpoint_age_ms"] or 0.0) / 1e3 for s in after),
                             default=math.nan),
        "level_out": first(level, level),
        "motors_off": first(lambda s: not any(s["pwm"]), locked),
        "locked": first(lambda s: s["locked"], locked),
    }


def _rss_kib(pid: int | str = "self") -> int:
    with open(f"/proc/{pid}/status", encoding="ascii") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return -1


def _child(argv: list[str] | None = None) -> int:
    from cfindi.mock import MockCrazyflie

    p = argparse.ArgumentParser(prog="python -m cfindi.reliability.mockhost")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--controller", type=int, default=0)
    args = p.parse_args(argv)
    m = MockCrazyflie(port=0, speed="realtime", seed=args.seed, controller=args.controller)
    trace: list[dict] = []
    lock = threading.Lock()
    stop = threading.Event()
    period = [0.0]

    def sampler() -> None:
        while not stop.is_set():
            dt = period[0]
            if dt <= 0:
                stop.wait(0.05)
                continue
            try:
                snap = m.server.call(lambda: _snapshot(m), timeout=2.0)
            except Exception:  # noqa: BLE001 - the loop is stopping
                break
            with lock:
                trace.append(snap)
            stop.wait(dt)

    threading.Thread(target=sampler, name="mockhost-trace", daemon=True).start()
    out = sys.stdout
    out.write(json.dumps({"uri": m.uri, "pid": os.getpid()}) + "\n")
    out.flush()
    try:
        for line in sys.stdin:
            req = json.loads(line)
            cmd = req.pop("cmd")
            if cmd == "state":
                rep: Any = m.server.call(lambda: _snapshot(m))
            elif cmd == "trace_start":
                with lock:
                    trace.clear()
                period[0] = float(req.get("period", 0.01))
                rep = {"ok": True}
            elif cmd == "trace":
                with lock:
                    rep, trace[:] = list(trace), []
            elif cmd == "faults":
                m.set_faults(**req)
                rep = {"ok": True}
            elif cmd == "silent":
                m.go_silent(float(req["s"]))
                rep = {"ok": True}
            elif cmd == "log_sends_start":
                m.server.call(m.server.record_log_sends)
                rep = {"ok": True}
            elif cmd == "log_sends":
                rep = m.server.call(lambda: [list(r) for r in (m.server.log_sends or ())])
            elif cmd == "stats":
                srv = m.server
                rep = m.server.call(lambda: {
                    "rx": srv.rx_count, "tx": srv.tx_count, "dropped_in": srv.faults.dropped_in,
                    "dropped_out": srv.faults.dropped_out, "errors": list(srv.errors)})
                rep.update(rss_kib=_rss_kib(), threads=threading.active_count())
            elif cmd == "quit":
                out.write(json.dumps({"ok": True}) + "\n")
                out.flush()
                break
            else:
                rep = {"error": f"unknown command {cmd!r}"}
            out.write(json.dumps(rep) + "\n")
            out.flush()
    finally:
        stop.set()
        m.stop()
    return 0


class MockHost:
    """Spawn and drive a :func:`_child` process (``with MockHost() as h: h.uri``)."""

    def __init__(self, seed: int = 1, controller: int = 0, start_timeout: float = 60.0) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "cfindi.reliability.mockhost", "--seed", str(seed),
             "--controller", str(controller)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        self._lock = threading.Lock()
        hello = self._readline(start_timeout)
        self.uri: str = hello["uri"]
        self.pid: int = hello["pid"]

    def _readline(self, timeout: float) -> Any:
        box: list[str] = []
        t = threading.Thread(target=lambda: box.append(self.proc.stdout.readline()), daemon=True)
        t.start()
        t.join(timeout)
        if not box or not box[0]:
            self.close()
            raise LinkError("mock host process did not answer")
        return json.loads(box[0])

    def request(self, cmd: str, timeout: float = 20.0, **kw: Any) -> Any:
        with self._lock:
            self.proc.stdin.write(json.dumps({"cmd": cmd, **kw}) + "\n")
            self.proc.stdin.flush()
            return self._readline(timeout)

    def state(self) -> dict:
        return self.request("state")

    def faults(self, **kw: float) -> None:
        self.request("faults", **kw)

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write('{"cmd": "quit"}\n')
                self.proc.stdin.flush()
                self.proc.wait(10)
            except (OSError, subprocess.TimeoutExpired, ValueError):
                self.proc.kill()
                self.proc.wait(5)
        for f in (self.proc.stdin, self.proc.stdout):
            try:
                f.close()
            except OSError:
                pass

    def __enter__(self) -> MockHost:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


if __name__ == "__main__":
    sys.exit(_child())
