"""The offboard loop scheduled late (issue 13 item 0): late samples with newer ones queued
behind them are skipped instead of stepped on in a burst, dt is measured, one clear warning per
episode, and the failsafe when the rate stays below its stated limit (30 Hz for 1 s at 100 Hz)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cfindi.errors import ConfigError
from cfindi.offboard.pacing import PacingConfig, PacingState, pacing_step
from cfindi.offboard.safety import Mode, SafetyConfig, SafetyInputs, SafetyState, safety_step

CFG = PacingConfig.for_rate(100.0)


def _run(t_cf, t_host, backlog=None, st=None):
    st = st or PacingState()
    backlog = [None] * len(t_cf) if backlog is None else backlog
    out = []
    for a, b, q in zip(t_cf, t_host, backlog):
        st, d = pacing_step(st, float(a), float(b), CFG, q)
        out.append(d)
    return st, out


def test_on_time_and_jittery_samples_are_all_stepped_at_100hz():
    rng = np.random.default_rng(1)
    t_cf = 0.01 * np.arange(300)
    # 10 ms latency + 0..20 ms jitter (the link-fault test's latency20): late, but the newest
    t_host = 50.0 + t_cf + 0.010 + rng.uniform(0.0, 0.020, 300)
    for backlog in (None, [False] * 300):
        st, ds = _run(t_cf, t_host, backlog)
        assert all(d.step for d in ds) and st.skipped == 0
        assert not any(d.warning for d in ds) and not any(d.slow for d in ds)
        assert ds[-1].rate_hz == pytest.approx(100.0, rel=1e-6)
        assert ds[-1].dt == pytest.approx(0.01)


def test_a_stall_gives_one_step_not_a_catch_up_burst_and_one_warning():
    t_cf = 0.01 * np.arange(60)
    t_host = 50.0 + t_cf + 0.002
    # the host stalls 80 ms at sample 20: samples 20..28 all queued, handled within 1 ms
    t_host[20:29] = t_host[28] + 1e-4 * np.arange(9)
    backlog = [False] * 60
    backlog[20:28] = [True] * 8  # the link's queue is empty again only at sample 28
    st, ds = _run(t_cf, t_host, backlog)
    burst = ds[20:29]
    assert sum(d.step for d in burst) == 1 and burst[-1].step  # only the newest one
    assert st.skipped == 8
    assert burst[-1].dt == pytest.approx(0.09)  # measured: 90 ms since the last step
    warnings = [d.warning for d in ds if d.warning]
    assert len(warnings) == 1 and "late" in warnings[0] and "30 Hz" in warnings[0]
    assert not any(d.slow for d in ds)  # a single stall is not the failsafe
    assert all(d.step for d in ds[29:])  # back on time
    # backlog unknown: only samples more than 5 periods late are skipped
    st, ds = _run(t_cf, t_host, None)
    assert all((d.lag > CFG.skip_s) != d.step for d in ds[20:29])
    assert sum(not d.step for d in ds[20:29]) == 3  # the samples 80, 70, 60 ms late


def test_a_setpoint_at_least_every_max_gap_even_when_everything_is_late():
    t_cf = 0.01 * np.arange(100)
    t_host = 50.0 + 0.002 + t_cf * 3.0  # the host falls further behind at every sample
    t_host[0] = 50.0  # the first sample sets the baseline
    st, ds = _run(t_cf, t_host, [True] * 100)
    stepped = t_cf[[d.step for d in ds]]
    assert np.all(np.diff(stepped) <= CFG.max_gap_s + 1e-9)
    assert st.skipped > 50


def test_rate_below_the_limit_for_a_second_means_failsafe_and_only_then():
    t_cf = 0.04 * np.arange(80)  # 3 of 4 samples lost on the way: 25 Hz
    t_host = 50.0 + t_cf + 0.002
    st, ds = _run(t_cf, t_host)
    slow_at = next(i for i, d in enumerate(ds) if d.slow)
    below_at = next(i for i, d in enumerate(ds) if d.rate_hz < CFG.min_rate_hz)
    assert (t_cf[slow_at] - t_cf[below_at]) == pytest.approx(CFG.slow_s, abs=0.041)
    assert [d.warning for d in ds if d.warning][0].startswith("offboard loop scheduled late: "
                                                              "loop rate")
    # the failsafe takes over: HOVER with the reason
    s = safety_step(SafetyState(), SafetyInputs(now=1.0, pos=np.zeros(3), tilt=0.0,
                                                telemetry_age=0.0, loop_slow=True),
                    SafetyConfig())
    assert s.mode == Mode.HOVER and "too slow" in s.reason
    # a rate back above the limit clears the flag
    t2 = t_cf[-1] + 0.01 * np.arange(1, 200)
    st, ds2 = _run(t2, 50.0 + t2 + 0.002, st=st)
    assert not ds2[-1].slow and ds2[-1].rate_hz > 95.0
    # 20 % loss each way (~64 samples/s, the link-fault requirement): no failsafe
    rng = np.random.default_rng(3)
    keep = rng.uniform(size=2000) < 0.64
    t3 = 0.01 * np.arange(2000)[keep]
    _, ds3 = _run(t3, 50.0 + t3 + 0.002)
    assert not any(d.slow for d in ds3) and 55 < ds3[-1].rate_hz < 80


def test_scattered_late_samples_are_one_episode_with_one_warning():
    """Regression: on a loaded host (a demo beside four CPU burners) every isolated late sample
    started a new episode: 66 warning lines in one flight. Late samples closer together than
    quiet_s are one episode; after quiet_s on time the next one warns again."""
    t_cf = 0.01 * np.arange(2000)  # 20 s at 100 Hz
    t_host = 50.0 + t_cf + 0.002
    late = np.zeros(2000, bool)
    late[[100, 250, 400, 550, 700]] = True  # one late sample every 1.5 s ...
    late[1900] = True  # ... and one after 12 s on time
    t_host[late] += 0.08
    backlog = [bool(x) for x in late]
    _, ds = _run(t_cf, t_host, backlog)
    warned_at = [i for i, d in enumerate(ds) if d.warning]
    assert sum(not d.step for d in ds) == 6
    assert warned_at == [100, 1900], warned_at


def test_bad_pacing_limits_are_refused():
    with pytest.raises(ConfigError):
        PacingConfig(late_s=0.08)
    with pytest.raises(ConfigError):
        PacingConfig(min_rate_hz=90.0, warn_rate_hz=80.0)
    with pytest.raises(ConfigError):
        PacingConfig(slow_s=math.nan)
