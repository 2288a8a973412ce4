"""Pacing of the offboard loop when the ground station is scheduled late (pure, explicit state).

The loop steps on telemetry samples. When the host falls behind (CPU load, GIL, a stall),
samples queue up in cflib and arrive in a burst; stepping on each would send a burst of stale
setpoints. :func:`pacing_step` decides per sample, from the Crazyflie time ``t_cf`` and the host
arrival time ``t_host`` [s]:

* **lag** = (t_host - t_cf) - baseline, where the baseline is the smallest offset seen (the
  delivery latency of an on-time sample; it may creep up by ``baseline_creep`` s per s, for
  clock drift). A sample is **skipped** when a newer one is waiting behind it: ``backlog`` True
  (packets queued in the link) and later than ``late_s`` (half a period); when the backlog is not
  known (None), when later than ``skip_s`` (5 periods); never when the backlog is known empty
  (it is the newest: a late sample on a jittery link is still stepped on). In every case a step
  at least every ``max_gap_s`` of Crazyflie time: no catch-up bursts, and setpoints keep going.
* **measured dt**: Crazyflie time between the samples actually stepped on; the loop **rate**
  [Hz] is 1 / its average over about ``rate_tau_s`` of steps.
* **warning** once per episode when the rate drops below ``warn_rate_hz`` or samples are skipped;
  **slow** (-> the failsafe) when the rate stays below ``min_rate_hz`` for ``slow_s``.

Defaults (100 Hz loop): warn below 80 Hz, failsafe below 30 Hz for 1 s. Not higher: a flight
with 20 % datagram loss each way (~64 telemetry samples/s, rate windows dipping to ~45 Hz) is
required to hover within 10 cm without a failsafe (tests/reliability/test_link_faults.py), and
does. Below 30 Hz the outer loop (gains designed at 100 Hz) runs with over 3x its design delay.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from cfindi.errors import ConfigError


@dataclass(frozen=True)
class PacingConfig:
    """Limits of the loop's pacing [s, Hz] (see the module docstring)."""

    period_s: float = 0.01
    late_s: float = 0.005
    skip_s: float = 0.05
    max_gap_s: float = 0.1
    rate_tau_s: float = 0.2
    warn_rate_hz: float = 80.0
    min_rate_hz: float = 30.0
    slow_s: float = 1.0
    baseline_creep: float = 0.01
    #: an episode of lateness ends (and the next one warns again) only after this long on time
    #: [s of Crazyflie time]: scattered late samples on a loaded host are one episode, one line
    quiet_s: float = 5.0

    def __post_init__(self) -> None:
        vals = (self.period_s, self.late_s, self.skip_s, self.max_gap_s, self.rate_tau_s,
                self.warn_rate_hz, self.min_rate_hz, self.slow_s, self.baseline_creep,
                self.quiet_s)
        if not all(math.isfinite(v) and v > 0 for v in vals):
            raise ConfigError(f"pacing limits must be finite and > 0: {vals}")
        if not self.late_s <= self.skip_s < self.max_gap_s or self.skip_s <= self.period_s:
            raise ConfigError("need late_s <= skip_s < max_gap_s and skip_s > period_s")
        if not self.min_rate_hz <= self.warn_rate_hz:
            raise ConfigError("need min_rate_hz <= warn_rate_hz")

    @staticmethod
    def for_rate(rate_hz: float) -> PacingConfig:
        """Defaults scaled to a loop at ``rate_hz`` [Hz]."""
        p = 1.0 / rate_hz
        return PacingConfig(period_s=p, late_s=0.5 * p, skip_s=5 * p, max_gap_s=10 * p,
                            rate_tau_s=20 * p, warn_rate_hz=0.8 * rate_hz,
                            min_rate_hz=0.3 * rate_hz)


@dataclass(frozen=True)
class PacingState:
    baseline: float = math.inf  #: smallest t_host - t_cf seen [s]
    t_host_prev: float = math.nan
    t_cf_step: float = math.nan  #: Crazyflie time of the last sample stepped on [s]
    gap_avg: float = math.nan  #: averaged Crazyflie time between steps [s]
    slow_since: float = math.nan  #: Crazyflie time the rate went below min_rate_hz [s]
    warned: bool = False
    late_t: float = math.nan  #: Crazyflie time of the last late sample of the episode [s]
    steps: int = 0
    skipped: int = 0


@dataclass(frozen=True)
class PacingDecision:
    step: bool  #: run the control step on this sample
    dt: float  #: measured Crazyflie time since the last stepped sample [s] (nan: first)
    lag: float  #: how late this sample is [s]
    rate_hz: float
    slow: bool  #: rate below min_rate_hz for slow_s: the failsafe should take over
    warning: str = ""  #: non-empty once when an episode of lateness starts


def pacing_step(st: PacingState, t_cf: float, t_host: float, cfg: PacingConfig,
                backlog: bool | None = None) -> tuple[PacingState, PacingDecision]:
    """One telemetry sample (``backlog``: more packets already queued behind it, None if not
    known); returns the new state and what to do with the sample."""
    offset = t_host - t_cf
    base = st.baseline
    if math.isfinite(base) and math.isfinite(st.t_host_prev):
        base += cfg.baseline_creep * max(0.0, t_host - st.t_host_prev)
    base = min(base, offset)
    lag = offset - base
    gap = t_cf - st.t_cf_step if math.isfinite(st.t_cf_step) else math.inf
    stale = (lag > cfg.late_s if backlog else False) if backlog is not None else lag > cfg.skip_s
    step = not (stale and gap < cfg.max_gap_s - 1e-6)  # (1 µs: float rounding)
    g, slow_since, warned = st.gap_avg, st.slow_since, st.warned
    warning = ""
    if step and math.isfinite(gap) and gap > 0:
        a = min(1.0, cfg.period_s / cfg.rate_tau_s)
        g = gap if not math.isfinite(g) else g + a * (gap - g)
    rate = 1.0 / g if math.isfinite(g) and g > 0 else math.nan
    if math.isfinite(rate) and rate < cfg.min_rate_hz:
        slow_since = t_cf if math.isnan(slow_since) else slow_since
    else:
        slow_since = math.nan
    slow = not math.isnan(slow_since) and t_cf - slow_since >= cfg.slow_s
    late = (not step) or (math.isfinite(rate) and rate < cfg.warn_rate_hz)
    late_t = t_cf if late else st.late_t
    if late and not warned:
        warned = True
        what = (f"a sample {lag * 1e3:.0f} ms late skipped (no catch-up burst)" if not step else
                f"loop rate {rate:.0f} Hz below {cfg.warn_rate_hz:.0f} Hz")
        warning = (f"offboard loop scheduled late: {what}; failsafe if below "
                   f"{cfg.min_rate_hz:.0f} Hz for {cfg.slow_s:g} s")
    elif (not late and warned and lag <= cfg.late_s and rate >= cfg.warn_rate_hz
          and t_cf - late_t >= cfg.quiet_s):
        warned = False  # episode over (on time for quiet_s): the next one warns again
    new = replace(st, baseline=base, t_host_prev=t_host, gap_avg=g, slow_since=slow_since,
                  warned=warned, late_t=late_t, steps=st.steps + step, skipped=st.skipped + (not step),
                  t_cf_step=t_cf if step else st.t_cf_step)
    return new, PacingDecision(step, gap if step else math.nan, lag, rate, slow, warning)
