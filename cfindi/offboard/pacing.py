"""Pacing of the offboard loop when the ground station is scheduled late (pure, explicit state).

The loop steps on telemetry samples. When the host falls behind (CPU load, GIL, a stall),
samples queue up in cflib and arrive in a burst; stepping on each would send a burst of stale
setpoints. :func:`pacing_step` decides per sample, from the Crazyflie time ``t_cf`` and the host
arrival time ``t_host`` [s]:

* **lag** = (t_host - t_cf) - baseline, where the baseline is the smallest offset seen (the
  delivery latency of an on-time sample; it may creep up by ``baseline_creep`` s per s, for
  clock drift). A sample later than ``late_s`` (default 1.5 periods), or more than half a period
  late while arriving within a quarter period of the previous one (a burst), is **skipped** (a
  newer one is queued behind it), unless the last step is already ``max_gap_s`` of Crazyflie
  time old: no catch-up bursts, and a setpoint at least every ``max_gap_s``.
* **measured dt**: Crazyflie time between the samples actually stepped on; its exponential
  average (time constant ``rate_tau_s``) gives the loop **rate** [Hz].
* **warning** once per episode when the rate drops below ``warn_rate_hz`` or samples are skipped;
  **slow** (-> the failsafe) when the rate stays below ``min_rate_hz`` for ``slow_s``.

Defaults (100 Hz loop): warn below 80 Hz, failsafe below 50 Hz for 0.5 s. 50 Hz is where the
thesis outer loop's margins are gone (its gains are designed at 100 Hz; half the rate doubles
the loop delay), and 0.5 s matches the firmware's own setpoint watchdog level-out.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from cfindi.errors import ConfigError


@dataclass(frozen=True)
class PacingConfig:
    """Limits of the loop's pacing [s, Hz] (see the module docstring)."""

    period_s: float = 0.01
    late_s: float = 0.015
    max_gap_s: float = 0.1
    rate_tau_s: float = 0.2
    warn_rate_hz: float = 80.0
    min_rate_hz: float = 50.0
    slow_s: float = 0.5
    baseline_creep: float = 0.01

    def __post_init__(self) -> None:
        vals = (self.period_s, self.late_s, self.max_gap_s, self.rate_tau_s, self.warn_rate_hz,
                self.min_rate_hz, self.slow_s, self.baseline_creep)
        if not all(math.isfinite(v) and v > 0 for v in vals):
            raise ConfigError(f"pacing limits must be finite and > 0: {vals}")
        if not self.period_s < self.late_s < self.max_gap_s:
            raise ConfigError("need period_s < late_s < max_gap_s")
        if not self.min_rate_hz <= self.warn_rate_hz:
            raise ConfigError("need min_rate_hz <= warn_rate_hz")

    @staticmethod
    def for_rate(rate_hz: float) -> PacingConfig:
        """Defaults scaled to a loop at ``rate_hz`` [Hz]."""
        p = 1.0 / rate_hz
        return PacingConfig(period_s=p, late_s=1.5 * p, max_gap_s=10 * p,
                            warn_rate_hz=0.8 * rate_hz, min_rate_hz=0.5 * rate_hz)


@dataclass(frozen=True)
class PacingState:
    baseline: float = math.inf  #: smallest t_host - t_cf seen [s]
    t_host_prev: float = math.nan
    t_cf_step: float = math.nan  #: Crazyflie time of the last sample stepped on [s]
    rate_hz: float = math.nan  #: averaged loop rate [Hz]
    slow_since: float = math.nan  #: Crazyflie time the rate went below min_rate_hz [s]
    warned: bool = False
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


def pacing_step(st: PacingState, t_cf: float, t_host: float,
                cfg: PacingConfig) -> tuple[PacingState, PacingDecision]:
    """One telemetry sample; returns the new state and what to do with the sample."""
    offset = t_host - t_cf
    base = st.baseline
    if math.isfinite(base) and math.isfinite(st.t_host_prev):
        base += cfg.baseline_creep * max(0.0, t_host - st.t_host_prev)
    base = min(base, offset)
    lag = offset - base
    gap = t_cf - st.t_cf_step if math.isfinite(st.t_cf_step) else math.inf
    # in a burst (this sample right behind the previous one) even half a period late is stale
    burst = math.isfinite(st.t_host_prev) and t_host - st.t_host_prev < 0.25 * cfg.period_s
    stale = lag > cfg.late_s or (burst and lag > 0.5 * cfg.period_s)
    step = not (stale and gap < cfg.max_gap_s - 1e-6)  # (1 µs: float rounding)
    rate, slow_since, warned = st.rate_hz, st.slow_since, st.warned
    warning = ""
    if step and math.isfinite(gap) and gap > 0:
        a = min(1.0, gap / cfg.rate_tau_s)
        inst = 1.0 / gap
        rate = inst if not math.isfinite(rate) else rate + a * (inst - rate)
    if math.isfinite(rate) and rate < cfg.min_rate_hz:
        slow_since = t_cf if math.isnan(slow_since) else slow_since
    else:
        slow_since = math.nan
    slow = not math.isnan(slow_since) and t_cf - slow_since >= cfg.slow_s
    late = (not step) or (math.isfinite(rate) and rate < cfg.warn_rate_hz)
    if late and not warned:
        warned = True
        what = (f"a sample {lag * 1e3:.0f} ms late skipped (no catch-up burst)" if not step else
                f"loop rate {rate:.0f} Hz below {cfg.warn_rate_hz:.0f} Hz")
        warning = (f"offboard loop scheduled late: {what}; failsafe if below "
                   f"{cfg.min_rate_hz:.0f} Hz for {cfg.slow_s:g} s")
    elif not late and warned and lag <= cfg.late_s and rate >= cfg.warn_rate_hz:
        warned = False  # episode over: the next one warns again
    new = replace(st, baseline=base, t_host_prev=t_host, rate_hz=rate, slow_since=slow_since,
                  warned=warned, steps=st.steps + step, skipped=st.skipped + (not step),
                  t_cf_step=t_cf if step else st.t_cf_step)
    return new, PacingDecision(step, gap if step else math.nan, lag, rate, slow, warning)
