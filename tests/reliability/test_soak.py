"""Short soak (CI): 16 s of offboard x steps with 5 % downlink loss. The 10-minute run is
``python -m cfindi.reliability soak --duration 600`` (docs/reliability.md)."""
from __future__ import annotations

import pytest

from cfindi.reliability.soak import run_soak

#: a soak run in real time (leaks, threads, sample loss over wall time)
pytestmark = pytest.mark.realtime


def test_soak_no_leak_no_thread_growth_no_unexplained_sample_loss(tmp_path, numbers):
    r = run_soak(16.0, tmp_path, loss_out=0.05, hold=4.0)
    numbers("soak_ci", r)
    assert r["status"] == "completed", r["reason"]
    assert r["mock_handler_errors"] == 0
    # threads: constant after the warm-up
    assert r["threads_max"] == r["threads_min"]
    # memory: growth other than the recorder's rows (by design) and bounded buffers filling up
    assert abs(r["traced_growth_unexplained_bytes"]) < 256 * 1024, r
    assert r["recorder_rows_added"] > 700 and r["bounded_entries_added"] > 0
    assert r["rss_growth_kib"] < 16 * 1024
    # samples: every delivered sample is in the log; every missing one was dropped on purpose
    assert r["log_complete"] and r["log_rows"] == r["recorder_rows"] > 1200
    assert 0 < r["log_lost_frames"] <= r["mock_dropped_out"]
    assert r["log_lost_frac"] < 2 * r["expected_lost_frac"]
