"""`cfindi bench offboard` end to end (structure and physics, not timing: timings are the bench's
job): mock in its own process over real UDP, every step matched to the vehicle's send time."""
from __future__ import annotations

import pytest

import argparse

import numpy as np

from cfindi.bench import offboard

#: the offboard bench flies a real-time mock in its own process and times it
pytestmark = pytest.mark.realtime


def test_bench_offboard_flies_and_splits_the_timing(tmp_path):
    dump = tmp_path / "timing.npz"
    args = argparse.Namespace(offboard_duration=3.0, offboard_mock="subprocess",
                              offboard_gains="firmware_like", offboard_no_pin=False,
                              offboard_rt=20, offboard_dump=str(dump), quick=False)
    r = offboard.run(args)
    assert r["status"] == "completed"
    assert r["hover_max_error_m"]["value"] < 0.05
    assert 95.0 < r["loop_rate_hz"]["value"] < 105.0
    t = r["timing"]
    # take-off 4 s + hover 3 s + land 2 s at 100 Hz, every step matched to the mock's send time
    assert t["steps"] > 700 and t["matched_vehicle_sends"] == t["steps"]
    assert 9.0 < t["loop_period_p50_ms"] < 11.0
    assert 0.0 < t["host_path_delay_p50_ms"] < t["host_path_delay_p99_ms"]
    assert r["machine_stalls"]["probes"] >= 1
    z = np.load(dump)
    assert z["timing"].shape == (t["steps"], 4) and np.all(np.isfinite(z["t_send"]))
    # causality: a sample is sent by the vehicle before the host steps on it
    assert np.all(z["timing"][:, 2] > z["t_send"])
