"""The offboard loop starved of CPU in flight (real time, real cflib, the in-process mock): it
skips the late samples instead of bursting, warns, and hands over to the failsafe (HOVER ->
LAND -> STOPPED) once its data is stale (age includes how late a sample arrives) or its rate
stays below 30 Hz for 1 s; the vehicle lands under control."""
from __future__ import annotations

import threading
import time

import pytest

from cfindi.mission import MissionRunner, mission_from_dict
from tests.mission.conftest import hover_only
from tests.mission.test_fly_mock import MAX_LANDING_DESCENT_MS
from tests.mock.conftest import wait_until

#: a subscriber that holds cflib's receive thread 25 ms per sample: the thread can take 40
#: samples/s of the 100/s that arrive (a ground station scheduled late)
HOG_S = 0.025


@pytest.mark.realtime
def test_a_starved_offboard_loop_fails_safe_and_lands(mock_factory, tmp_path):
    m = mock_factory(speed="realtime", seed=1)
    runner = MissionRunner(mission_from_dict(hover_only("offboard", 8.0)), uri=m.uri,
                           out_dir=tmp_path)
    hovering = threading.Event()
    runner.progress.connect(lambda p: hovering.set() if p.kind == "start" and "hover" in p.title
                            else None)
    runner.start()
    assert hovering.wait(30.0)
    assert wait_until(lambda: abs(m.read(lambda v: float(v.x[0, 2])) + 0.5) < 0.05, 10.0)
    ctrl = runner.flight.ctrl
    ctrl.stream.on_sample.connect(lambda _s: time.sleep(HOG_S))  # load, not synchronisation
    vz_max, deadline = 0.0, time.monotonic() + 40.0
    while runner._thread.is_alive() and time.monotonic() < deadline:
        vz_max = max(vz_max, m.read(lambda v: float(v.x[0, 5])))  # NED: + = down
        threading.Event().wait(0.02)
    rep = runner.join(5.0)
    # the data falls behind first (stale: its age includes how late it arrives), then the rate
    assert rep.status == "aborted" and ("too slow" in rep.reason or "stale" in rep.reason), \
        (rep.status, rep.reason)
    modes = [e[1] for e in rep.failsafe_events]
    assert modes[:1] == ["hover"] and modes[-1] == "stopped", modes
    assert ctrl.pacing.skipped > 10  # late samples were skipped, not stepped on in bursts
    assert any("scheduled late" in w for w in ctrl.pacing_warnings), ctrl.pacing_warnings
    assert m.read(lambda v: float(v.x[0, 2])) > -0.05  # on the ground
    # MAX_LANDING_DESCENT_MS: the 5 cm stop-height drop reaches 1.0 m/s, a fall from 0.5 m 3.1
    assert vz_max < MAX_LANDING_DESCENT_MS, f"descent at {vz_max:.2f} m/s: a fall, not a landing"
