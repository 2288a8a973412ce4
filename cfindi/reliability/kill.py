"""Data safety: SIGKILL the ground station (``cfindi fly`` in its own process) mid-mission.

The mock runs in a third process (:class:`MockHost`) and is observed through its pipe. After
the kill: the flight log must be readable up to about its last second (the writer flushes every
0.5 s and fsyncs every 1 s) and the vehicle must fail safe by its own watchdog (level-out after
500 ms without setpoints, motors off and locked after 2 s).
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

from cfindi.reliability.mockhost import MockHost, watchdog_times

MISSION = """[mission]
name = "killme"
mode = "{mode}"
[[steps]]
type = "arm"
[[steps]]
type = "takeoff"
height = 0.5
duration = 1.5
hold = 1.0
[[steps]]
type = "hover"
duration = 30.0
[[steps]]
type = "land"
"""


def _rows_airborne(csv: Path) -> tuple[int, float]:
    """(rows, seconds of log with stateEstimate.z > 0.4 m) of a log being written."""
    try:
        text = csv.read_text(encoding="utf-8")
    except OSError:
        return 0, 0.0
    lines = text.splitlines()
    if len(lines) < 3:
        return 0, 0.0
    cols = lines[0].split(",")
    iz, it = cols.index("stateEstimate.z"), cols.index("time")
    t_air = []
    for ln in lines[1:-1]:
        parts = ln.split(",")
        try:
            if parts[iz] and float(parts[iz]) > 0.4:
                t_air.append(float(parts[it]))
        except (ValueError, IndexError):
            continue
    return len(lines) - 1, (t_air[-1] - t_air[0]) if len(t_air) > 1 else 0.0


def run_kill(out_dir: str | Path, mode: str = "offboard", airborne_s: float = 2.0,
             seed: int = 1) -> dict:
    """Fly, SIGKILL the ground station after ``airborne_s`` of logged hover, then measure."""
    from cfindi.logs import read_log

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    mission = out_dir / "killme.toml"
    mission.write_text(MISSION.format(mode=mode), encoding="utf-8")
    csv = out_dir / f"killme_{mode}.csv"
    res: dict = {"mode": mode}
    err_path = out_dir / "ground_station.stderr"
    with MockHost(seed=seed) as host, open(err_path, "w", encoding="utf-8") as err_fh:
        host.request("trace_start", period=0.01)
        gs = subprocess.Popen([sys.executable, "-m", "cfindi.cli.main", "fly", str(mission),
                               "--uri", host.uri, "--out", str(out_dir)],
                              stdout=subprocess.DEVNULL, stderr=err_fh)
        deadline = time.monotonic() + 40.0
        air = 0.0
        while time.monotonic() < deadline and gs.poll() is None:
            _, air = _rows_airborne(csv)
            if air >= airborne_s:
                break
            threading.Event().wait(0.1)
        if gs.poll() is not None:
            err_fh.flush()
            tail = err_path.read_text(encoding="utf-8")[-800:]
            raise RuntimeError(f"ground station ended by itself (exit {gs.returncode}): {tail}")
        t_kill = time.monotonic()
        os.kill(gs.pid, signal.SIGKILL)
        gs.wait(10)
        res["exit_signal"] = -gs.returncode
        # the vehicle on its own: wait (bounded) for its watchdog to lock it
        deadline = time.monotonic() + 6.0
        st = host.state()
        while time.monotonic() < deadline and not (st["locked"] and not any(st["pwm"])):
            threading.Event().wait(0.05)
            st = host.state()
        threading.Event().wait(0.6)  # keep tracing until it has landed (falls ~0.3 s)
        st = host.state()
        trace = host.request("trace", timeout=30)
    after = [s for s in trace if s["t"] >= t_kill]
    # the watchdog runs on the vehicle's (sim) clock: measure it there
    sim_k = after[0]["sim_t"]
    wd = watchdog_times(after)
    last_sp = wd["last_setpoint"]
    res.update(
        kill_airborne_logged_s=air,
        last_setpoint_before_kill_s=sim_k - last_sp,
        level_out_after_last_setpoint_s=wd["level_out"] - last_sp,
        motors_off_after_last_setpoint_s=wd["motors_off"] - last_sp,
        locked_after_last_setpoint_s=wd["locked"] - last_sp,
        roll_pitch_max_during_level_out_deg=max(
            (max(abs(s["roll"]), abs(s["pitch"])) for s in after if s["sup"] == "WARNING_LEVEL_OUT"),
            default=math.nan),
        final={k: st[k] for k in ("pos", "pwm", "sup", "locked")})
    log = read_log(csv)
    host_t = log["host.t"]
    ok = np.isfinite(host_t)
    res.update(log_rows=len(log), log_truncated=bool(log.truncated),
               log_complete_flag=bool(getattr(log.meta, "complete", False)),
               log_last_row_before_kill_s=t_kill - float(host_t[ok][-1]) if ok.any() else math.nan,
               log_time_increasing=bool(np.all(np.diff(log.time) > 0)),
               log_path=str(csv))
    return res
