"""Lockstep flights (docs/lockstep.md): the mock's sim time advances only when the ground station
has acted on the previous period, so a flight is a deterministic function of its seed."""
from __future__ import annotations

from pathlib import Path

from cfindi.mission import MissionRunner, mission_from_dict

from .conftest import hover_only, short_demo


def _fly(lockstep_pair, tmp: Path, mission: dict, seed: int):
    m, clk = lockstep_pair(seed=seed)
    rep = MissionRunner(mission_from_dict(mission), uri=m.uri, out_dir=tmp, clock=clk).run()
    assert rep.status == "completed", rep.reason
    return rep, Path(rep.log).read_bytes(), clk


def test_same_seed_gives_bit_identical_flight_logs(lockstep_pair, tmp_path):
    mission = hover_only("offboard", 2.0)
    rep1, log1, clk1 = _fly(lockstep_pair, tmp_path / "a", mission, seed=7)
    rep2, log2, clk2 = _fly(lockstep_pair, tmp_path / "b", mission, seed=7)
    assert log1 == log2
    assert rep1.duration_s == rep2.duration_s > 5.0  # sim time, to the bit
    # the loop ran at exactly one step per period of sim time
    assert rep1.loop["rate_hz"] == rep2.loop["rate_hz"]
    assert abs(rep1.loop["rate_hz"] - 100.0) < 1e-6 and rep1.loop["missed"] == 0
    # and the comparison can fail: another seed (sensor noise) gives another log
    _, log3, _ = _fly(lockstep_pair, tmp_path / "c", mission, seed=8)
    assert log3 != log1


def test_short_demo_both_modes_meet_their_criteria(lockstep_pair, tmp_path):
    for mode in ("onboard", "offboard"):
        rep, _, _ = _fly(lockstep_pair, tmp_path / mode, short_demo(mode), seed=1)
        failed = [f"{s.title}: {r.criterion}: {r.detail}" for s in rep.steps for r in s.results
                  if not r.passed]
        assert not failed, (mode, failed)
        hover = next(s for s in rep.steps if s.type == "hover")
        assert hover.figures["hover.max_truth_error_m"] < 0.06
