"""The offboard timing breakdown and the stall probes' interval arithmetic (synthetic data)."""
from __future__ import annotations

import numpy as np

from cfindi.bench.offboard_timing import breakdown, match_sends
from cfindi.bench.stalls import overlap_time, overlaps


def _timing(t_send: np.ndarray, host_delay: np.ndarray, latency: float = 0.4e-3) -> np.ndarray:
    t_cf = np.arange(len(t_send)) * 0.01 + 5.0
    t_step = t_send + host_delay
    return np.c_[t_cf, t_step - 50e-6, t_step, t_step + latency]


def test_vehicle_burst_is_vehicle_pacing_not_host_jitter():
    # the vehicle pauses 50 ms then sends 5 samples at once; the host path is a constant 0.5 ms
    t_send = 100.0 + np.arange(400) * 0.01
    t_send[200:205] = t_send[205] - 1e-4
    rep = breakdown(_timing(t_send, np.full(400, 0.5e-3)), t_send, stalls=[])
    assert rep["loop_jitter_p99_ms"] > 9.0  # the user-visible period
    assert rep["vehicle_pacing_jitter_p99_ms"] > 9.0
    assert rep["host_added_jitter_p99_ms"] < 1e-6
    assert abs(rep["latency_p99_ms"] - 0.45) < 1e-6  # sample complete 50 us before the step


def test_host_delay_spike_is_host_jitter_unless_a_stall_explains_it():
    rng = np.random.default_rng(3)
    t_send = 100.0 + np.arange(1000) * 0.01
    d = 0.5e-3 + rng.uniform(0, 0.2e-3, 1000)
    spikes = np.arange(50, 1000, 50)  # 2 % of the samples arrive 6 ms late
    d[spikes] += 6e-3
    rep = breakdown(_timing(t_send, d), t_send, stalls=[])
    assert rep["host_added_jitter_p99_ms"] > 5.0
    stalls = [(t_send[i] + 1e-3, t_send[i] + 6e-3) for i in spikes]
    rep = breakdown(_timing(t_send, d), t_send, stalls=stalls)
    assert rep["host_added_jitter_p99_ms_excluding_machine_stalls"] < 0.25
    assert rep["host_paths_overlapping_machine_stalls"] == len(spikes)


def test_match_sends_takes_the_last_block_of_a_frame_and_wraps_24_bits():
    sends = np.array([[0, 1000, 10.000], [1, 1000, 10.002], [0, 1010, 10.010],
                      [0, (1 << 24) + 5 - (1 << 24), 20.0]])
    got = match_sends(np.array([1.000, 1.010, 1.020, (1 << 24) / 1000 + 0.005]), sends)
    assert got[0] == 10.002 and got[1] == 10.010 and np.isnan(got[2]) and got[3] == 20.0


def test_overlaps_and_overlap_time():
    stalls = [(1.0, 1.2), (0.5, 0.6), (1.1, 1.5)]
    m = overlaps(np.array([0.0, 0.55, 0.7, 1.4, 1.6]), np.array([0.4, 0.58, 0.9, 2.0, 2.0]), stalls)
    assert m.tolist() == [False, True, False, True, False]
    assert abs(overlap_time(0.0, 2.0, stalls) - 0.6) < 1e-12
    assert overlap_time(0.7, 0.9, stalls) == 0.0
