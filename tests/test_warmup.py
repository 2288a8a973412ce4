"""The warm-up touches every kernel family and reports the time each took."""
from __future__ import annotations

from cfindi.warmup import warm_up


def test_warm_up_runs_every_kernel_family():
    spent = warm_up()
    assert set(spent) == {"sim_thesis", "sim_firmware", "sim_batch", "sim_fused", "mock", "offboard"}
    assert all(v >= 0.0 for v in spent.values())
