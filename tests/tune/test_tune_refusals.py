"""Refusals and recovery of `cfindi tune` against the real mock over cflib, with short missions
(tmp files through TuneOptions) so each stays within seconds of flight."""
from __future__ import annotations

import json
import logging
import threading
import time

import pytest

from cfindi.errors import ParamError
from cfindi.fw import ident_names as FN
from cfindi.tune import TuneOptions, TuneRun
from cfindi.tune import stages as S
from cfindi.mock import MockCrazyflie

logging.getLogger("cflib").setLevel(logging.CRITICAL)
SAFETY = {"stale_s": 0.45}

VALIDATION = """[mission]
name = "tune_validation"
mode = "onboard"
[[steps]]
type = "arm"
[[steps]]
type = "takeoff"
height = 0.4
duration = 1.2
hold = 0.5
[[steps]]
type = "hover"
duration = 1.0
criteria = { max_error = 0.1 }
[[steps]]
type = "land"
duration = 1.2
"""
#: an "identification" flight whose log has no gyro/command columns: every estimator refuses
NO_LOG_IDENT = VALIDATION.replace('"tune_validation"', '"tune_identification"')


@pytest.fixture
def short(tmp_path):
    (tmp_path / "v.toml").write_text(VALIDATION)
    (tmp_path / "i.toml").write_text(NO_LOG_IDENT)
    return dict(validation=tmp_path / "v.toml", identification=tmp_path / "i.toml",
                safety=SAFETY, yes=True, reexcite=0, validate_runs=1,
                ident_flights=1)


@pytest.fixture
def mock_cf():
    m = MockCrazyflie(port=0, speed="realtime", seed=5, controller=3)
    try:
        yield m
    finally:
        m.stop()


@pytest.fixture
def lockstep_cf():
    """A lockstep mock (faster than real time, load-independent; docs/lockstep.md) and its
    clock (settle_s: the tune computes between flights while it holds sim time)."""
    from cfindi.clock import LockstepClock

    m = MockCrazyflie(port=0, speed="lockstep", seed=5, controller=3)
    clk = LockstepClock(settle_s=30.0)
    try:
        yield m, clk
    finally:
        clk.detach()
        m.stop()
    assert clk.settle_timeouts == 0, "a participant blocked outside the clock"


def test_unidentifiable_refused_nothing_uploaded(lockstep_cf, tmp_path, short):
    """An identification log the estimators cannot use: G1 unidentifiable -> exit 2, and the
    vehicle keeps its parameters."""
    mock_cf, clk = lockstep_cf
    before = {n: mock_cf.read(lambda v, n=n: v.params.get(n)) for n in FN.G1}
    rep = TuneRun(TuneOptions(uri=mock_cf.uri, out=tmp_path / "o", clock=clk, **short)).run()
    assert rep.status == "refused" and rep.exit_code == 2, rep.reason
    assert "not identifiable" in rep.reason and rep.reason.startswith("estimate")
    state = json.loads((tmp_path / "o" / "tune_state.json").read_text())
    assert state["stages"]["estimate"]["status"] == "refused"
    assert "apply" not in state["stages"]
    assert {n: mock_cf.read(lambda v, n=n: v.params.get(n)) for n in FN.G1} == before


def _lockstep_tune_steps(tmp_path, short, pause_s: float) -> tuple[int, str]:
    """A short lockstep tune (baseline, identification, refused estimate) that spends
    ``pause_s`` of wall time computing after the baseline; the mock's sim steps when the
    identification is done and the identification log's bytes."""
    from cfindi.clock import LockstepClock

    m = MockCrazyflie(port=0, speed="lockstep", seed=5, controller=3)
    clk = LockstepClock(settle_s=30.0)
    try:
        run = TuneRun(TuneOptions(uri=m.uri, out=tmp_path, clock=clk, **short))
        # a slow computation on the tune's thread (as an estimation under load would be)
        run.progress.connect(lambda ev: time.sleep(pause_s)
                             if ev.text == "baseline: done" else None)
        at = []
        run.progress.connect(lambda ev: at.append(m.server.clock.steps)
                             if ev.text == "identify: done" else None)
        rep = run.run()
        steps = at[0]
    finally:
        clk.detach()
        m.stop()
    assert rep.reason.startswith("estimate") and clk.settle_timeouts == 0, rep.reason
    return steps, (tmp_path / "identify" / "tune_identification_onboard.csv").read_text()


def test_lockstep_sim_time_does_not_run_while_the_tune_computes(tmp_path, short):
    """Regression: between flights sim time used to run on (the mock free-runs when no thread
    participates in the clock) for as long as the tune computed, so the next flight started at
    a load-dependent sim time, with other noise: runs of one seed differed. Now the tune holds
    sim time while it computes: a 1.5 s pause changes nothing."""
    s0, log0 = _lockstep_tune_steps(tmp_path / "a", short, 0.0)
    s1, log1 = _lockstep_tune_steps(tmp_path / "b", short, 1.5)
    assert s1 == s0
    assert log1 == log0


@pytest.mark.realtime  # link loss: the failsafe runs on wall time
def test_link_lost_mid_tune_then_resume(mock_cf, tmp_path, short):
    """The link goes silent during the baseline flight: the failsafe lands, the stage fails
    (exit 1), the state is kept; --resume re-flies the baseline and continues."""
    out = tmp_path / "o"
    run = TuneRun(TuneOptions(uri=mock_cf.uri, out=out, **short))

    def silence(ev):
        if ev.stage == "baseline" and "takeoff: ok" in ev.text:
            threading.Thread(target=mock_cf.go_silent, args=(0.8,), daemon=True).start()

    run.progress.connect(silence)
    rep = run.run()
    assert rep.status == "failed" and rep.exit_code == 1, rep.reason
    state = json.loads((out / "tune_state.json").read_text())
    assert state["stages"]["preflight"]["status"] == "done"
    assert state["stages"]["baseline"]["status"] == "failed"
    assert mock_cf.read(lambda v: float(v.x[0, 2])) > -0.05     # landed (NED z ~ 0)
    # the failsafe stopped the motors on the ground while the supervisor still counted the
    # vehicle as flying; with no setpoints its watchdog then locks it (fw: 2 s -> Locked,
    # reboot needed), as a user would power-cycle the vehicle before resuming
    deadline = time.monotonic() + 6.0
    while mock_cf.read(lambda v: v.supervisor.flying_state) and time.monotonic() < deadline:
        threading.Event().wait(0.1)
    if mock_cf.read(lambda v: v.supervisor.is_locked):
        mock_cf.server.call(mock_cf.core.vehicle.reboot)
    again = TuneRun(TuneOptions(uri=mock_cf.uri, out=out, resume=True, **short))
    texts = []
    again.progress.connect(lambda ev: texts.append(ev.text))
    rep2 = again.run()
    assert "preflight: done earlier (resumed)" in texts
    st2 = json.loads((out / "tune_state.json").read_text())["stages"]
    assert st2["baseline"]["status"] == "done" and st2["identify"]["status"] == "done"
    assert rep2.exit_code == 2 and "not identifiable" in rep2.reason  # the short ident


def test_flying_vehicle_refused(lockstep_cf, tmp_path, short):
    """A mission flies the vehicle (its runner thread) while the tune starts on the same
    link: refused in the preflight, nothing sent (lockstep: both threads in one clock)."""
    from cfindi.link.vehicle import Vehicle
    from cfindi.mission.runner import MissionRunner
    from cfindi.mission.spec import load_mission

    mock_cf, clk = lockstep_cf
    v = Vehicle(mock_cf.uri, clock=clk)
    v.connect(10.0)
    try:
        long_hover = (short["validation"].read_text()
                      .replace("duration = 1.0", "duration = 20.0"))
        f = tmp_path / "long.toml"
        f.write_text(long_hover)
        runner = MissionRunner(load_mission(f), vehicle=v, mode="onboard", clock=clk)
        flying = threading.Event()
        runner.progress.connect(lambda p: flying.set() if "takeoff: ok" in p.text else None)
        runner.start()
        assert flying.wait(15.0)
        rep = TuneRun(TuneOptions(uri=mock_cf.uri, out=tmp_path / "o", clock=clk, **short),
                      vehicle=v).run()
        runner.cancel()
        assert runner.join(15.0).status in ("cancelled", "completed")
    finally:
        v.close()
    assert rep.status == "refused" and rep.exit_code == 2
    assert "flying" in rep.reason and rep.reason.startswith("preflight")


def test_readback_mismatch_restores_previous(mock_cf, tmp_path, short):
    """Upload with one parameter reading back wrong: the ones already written go back to the
    previous values and the tune refuses (exit 2)."""
    from cfindi.link.vehicle import Vehicle
    from cfindi.tune.estimate import _gate

    v = Vehicle(mock_cf.uri)
    v.connect(10.0)
    try:
        run = TuneRun(TuneOptions(uri=mock_cf.uri, out=tmp_path / "o", **short), vehicle=v)
        pre = S.stage_preflight(run)
        run._save("preflight", "done", pre)
        cur = pre["current"]
        est = {n: _gate(n, cur[n] * 0.8, cur[n] * 0.02, cur[n]) for n in FN.G1}
        est[FN.G2] = _gate(FN.G2, 0.012, 0.001, cur[FN.G2])
        est["tau"] = _gate("tau", cur["tau"], 0.001, cur["tau"])          # not significant
        est["K_cmd"] = _gate("K_cmd", cur["K_cmd"], 1e-5, cur["K_cmd"])
        run._save("estimate", "done", {"estimates": {n: e.to_dict() for n, e in est.items()}})
        real_get = v.params.get
        lies = ["previous", "read-back"]

        def lying_get(name, **kw):   # g1_q's read-back after the write comes back different
            val = real_get(name, **kw)
            if name == FN.G1[1] and lies:
                if lies.pop(0) == "read-back":
                    return val * 1.5
            return val

        v.params.get = lying_get
        with pytest.raises(ParamError, match="previous parameters were restored"):
            S.stage_apply(run)
        v.params.get = real_get
        assert not lies
        onboard = {n: mock_cf.read(lambda vv, n=n: vv.params.get(n)) for n in FN.G1}
    finally:
        v.close()
    for n in FN.G1:
        assert onboard[n] == pytest.approx(cur[n], rel=1e-6), n
