"""Regression tests for defects the reliability campaign found and fixed (docs/reliability.md)."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

# Run in a fresh interpreter with the mock in a third process: numba is not loaded yet in the
# ground station, as in `cfindi fly`.
_COLD_START = r"""
import json, threading, time
import cflib.crtp
from cfindi.reliability.mockhost import MockHost
from cfindi.link import LinkState, Vehicle
from cfindi.offboard.controller import STATE_VARS, FlightController
from cfindi.offboard.reference import ReferenceTrack

cflib.crtp.init_drivers()
with MockHost(seed=1) as m:  # the mock (and its numba) in another process
    v = Vehicle(m.uri, cache_dir=False).connect(10.0)
    stream = v.telemetry.subscribe(list(STATE_VARS), 100.0)
    stream.wait_next(0, 5.0)
    gaps, last = [], [time.monotonic()]
    def on(_s):
        now = time.monotonic(); gaps.append(now - last[0]); last[0] = now
    stream.on_sample.connect(on)
    ref = ReferenceTrack()
    ctrl = FlightController(v, stream, mode="onboard", reference=ref)
    ctrl.ground_idle = True
    ctrl.start()
    n0 = len(gaps)
    # 1 s of telemetry after the start (100 samples at 100 Hz), or 5 s at most
    v.clock.wait_for(lambda: len(gaps) >= n0 + 100 or v.state != LinkState.CONNECTED, 5.0)
    state = v.state
    ctrl.stop(); v.close()
print(json.dumps({"max_gap_after_start_s": max(gaps[n0:]), "state": state.value,
                  "losses": v.stats().losses, "samples": len(gaps) - n0}))
"""


@pytest.mark.realtime  # a wall-clock gap of a real-time mock's telemetry (was deterministic part)
def test_first_sample_after_controller_start_does_not_stall_the_cflib_thread():
    """D1: the first decode_state() on cflib's receive thread loaded numba (0.3-1 s), the link
    monitor saw no packet for > 0.35 s and declared the link lost: 1 in 4-6 missions aborted
    and the vehicle fell when the firmware cut the motors. Fixed by a warm-up in start().

    Limit 0.2 s. Measured 2026-12-17, 6 runs of this script beside a -n 3 test run and two CPU
    hogs (load average 12-19): largest gap 14-36 ms per run; the defect gave 0.3-1 s."""
    out = subprocess.run([sys.executable, "-c", _COLD_START], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    r = json.loads(out.strip().splitlines()[-1])
    assert r["state"] == "connected" and r["losses"] == 0 and r["samples"] >= 100, r
    assert r["max_gap_after_start_s"] < 0.2, r
