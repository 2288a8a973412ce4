"""A non-finite command out of the offboard outer loop, against the mock through real cflib
(issue 13 item 6): it is never sent; the last valid command is held for one period, then the
failsafe's onboard position hold takes over (the vehicle keeps its altitude and lands)."""
from __future__ import annotations

import threading

import numpy as np

from cfindi.link.setpoints import AttitudeSetpoint, PositionSetpoint
from cfindi.mission import MissionRunner, mission_from_dict

from tests.mission.conftest import hover_only


def test_nan_command_holds_then_hovers_instead_of_falling(lockstep_pair, tmp_path):
    """Regression: limit_command mapped NaN to level attitude at minimum thrust (a fall).

    Lockstep (was a real-time flight in the deterministic part: its offboard loop on wall time
    could be scheduled late on a loaded machine); the waits below are deadlines, not paces."""
    m, clk = lockstep_pair(seed=4)
    runner = MissionRunner(mission_from_dict(hover_only("offboard", 6.0)), uri=m.uri,
                           out_dir=tmp_path, clock=clk)
    hovering = threading.Event()
    runner.progress.connect(lambda p: hovering.set() if p.kind == "start" and "hover" in p.title
                            else None)
    runner.start()
    assert hovering.wait(60.0)
    ctrl = runner.flight.ctrl
    sent: list[object] = []
    streamer = ctrl.vehicle.streamer
    transmit = streamer._transmit
    poisoned = threading.Event()

    # every setpoint that goes out to cflib: the telemetry thread's push() and the streamer
    # thread's own sends (it runs the controller when no push came for 1.5 periods, e.g. after
    # a late sample was skipped, and re-sends the held setpoint). Recording push() alone missed
    # the held command once under load when the streamer thread produced it (shake run 2).
    def record(sp, unlock):
        if poisoned.is_set():
            sent.append(sp)
        return transmit(sp, unlock)

    step = ctrl.outer.step_inplace

    def nan_after_poison(state, meas, ref, out):  # the outer loop starts producing NaN
        step(state, meas, ref, out)
        if poisoned.is_set():
            out[:] = np.nan

    streamer._transmit = record
    ctrl.outer.step_inplace = nan_after_poison
    z_hover = m.read(lambda v: float(v.x[0, 2]))
    last_valid = ctrl._last_valid
    poisoned.set()
    zs = []
    deadline = runner.clock() + 1.0  # the HOVER phase (hover_s = 1 s of sim time)
    seq = ctrl.stream.sequence
    while runner.clock() < deadline:
        assert ctrl.stream.wait_next(seq, 30.0) is not None
        seq = ctrl.stream.sequence
        zs.append(m.read(lambda v: float(v.x[0, 2])))
    rep = runner.join(60.0)
    streamer._transmit = transmit
    first = [sp for sp in sent if isinstance(sp, AttitudeSetpoint)]
    assert first and isinstance(sent[0], AttitudeSetpoint)
    n_att = sent.index(next(sp for sp in sent if isinstance(sp, PositionSetpoint)))
    assert sent[:n_att] == first  # attitude commands only before the failsafe, none after
    # the held command is a copy of a valid one (the one before the NaN, or a later valid one)
    assert all(np.isfinite([sp.roll, sp.pitch, sp.yaw_rate]).all() for sp in first)
    # one held command (+ at most one valid step before the NaN); a re-send of the held one is
    # the same object
    assert len({id(sp) for sp in first}) <= 2, first
    assert last_valid is not None
    assert any(isinstance(sp, PositionSetpoint) for sp in sent)
    assert rep.status == "aborted" and "not finite" in rep.reason, rep.reason
    assert [e[1] for e in rep.failsafe_events] == ["hover", "land", "stopped"]
    # it held its altitude through the HOVER phase (the old behaviour: thrust 0, a fall from
    # 0.4-0.5 m). The hand-over from host attitude control to the onboard position loop sags
    # by ~0.12 m on the mock (measured: 0.42 -> 0.30 m, then held): the firmware's outer-loop
    # thrust state is never reset while it is unused (firmware-indi.md 2.1), as after a link
    # loss; the limit leaves room for that, not for a fall
    assert max(z - z_hover for z in zs) < 0.2, (z_hover, np.round(zs, 3).tolist())
    assert m.read(lambda v: float(v.x[0, 2])) > -0.1  # landed
