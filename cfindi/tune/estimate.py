"""The tune's ONE coupling to the estimators of cfindi.ident (actuator -> effectiveness ->
thrust map), their intervals and the gate.

Order: the actuator time constant T first (from the open-loop thrust steps), then G1/G2 and
K_cmd with that T as the actuator model (G1 is nearly proportional to the assumed T). Each
quantity becomes an :class:`Estimate` with a 95 % half-width and a status:

* ``ok``: identifiable (relative half-width <= the gate's limit) -> proposed;
* ``wide``: interval too wide -> the pipeline re-excites (bounded retries), else kept;
* ``unidentifiable``: the estimator refused -> the current value is kept and reported.

``significant`` says whether the proposed value differs from the current one by more than its
interval (the default mock must come out "nothing significant").
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

from cfindi.errors import CfindiError
from cfindi.fw import ident_names as FN

#: relative 95 % half-width above which an estimate is "wide" (re-excite / keep current)
GATE_REL_CI = {"tau": 0.15, FN.G1[0]: 0.10, FN.G1[1]: 0.10, FN.G1[2]: 0.15, FN.G2: 0.35,
               "K_cmd": 0.20}
#: relative 95 % half-width above which a µSD estimate asks for one more identification flight
#: although it is usable (the flights are then combined by inverse variance): G1 is asked to 5 %
REFINE_REL_CI = {FN.G1[0]: 0.05, FN.G1[1]: 0.05, FN.G1[2]: 0.05}
#: accelerometer low-pass of the Crazyflie (30 Hz, 2nd order) the actuator fit accounts for
ACC_LPF_HZ = 30.0
#: gyro low-pass (80 Hz, 2nd order) modelled for firmware-written (µSD) logs, whose rates are
#: the filtered ones at 500 Hz (the 100 Hz radio log samples too slowly for it to matter)
GYRO_LPF_HZ = 80.0
#: low-frequency group delay [s] of that filter (2ζ/ω_c, ζ = 1/√2): 2.81 ms
GYRO_LPF_DELAY_S = math.sqrt(2.0) / (2.0 * math.pi * GYRO_LPF_HZ)
#: the actuator model in the firmware's form (what act_dyn_* get): the rotors' τ plus the gyro
#: filter's delay. The firmware's u_f = H·A·u has no delay term while its Ω̇_f passes the 80 Hz
#: filter; the first-order lag with the same mean delay as rotor lag + filter is τ + 2ζ/ω_c
#: (docs/tune.md "act_dyn in the firmware's form")
ACT_TAU = "act_dyn_tau"


@dataclass
class Estimate:
    """One identified quantity in firmware units (``tau`` [s], g1 [rad/s² per unit], g2 per
    2 ms step, K_cmd [m/s² per unit])."""

    name: str
    value: float
    ci95: float
    status: str            #: ok | wide | unidentifiable
    current: float         #: value on the vehicle before the tune (NaN if unknown)
    detail: str = ""

    @property
    def rel_ci(self) -> float:
        return abs(self.ci95 / self.value) if self.value else math.inf

    @property
    def significant(self) -> bool:
        """Interval excludes the current value (only meaningful for status ok)."""
        return (self.status == "ok" and math.isfinite(self.current)
                and abs(self.value - self.current) > self.ci95)

    @property
    def proposed(self) -> float:
        """What the tune would set: the estimate if ok and significant, else the current."""
        return self.value if self.significant else self.current

    def to_dict(self) -> dict:
        return {**asdict(self), "rel_ci": self.rel_ci, "significant": self.significant,
                "proposed": self.proposed}


def _gate(name: str, value: float, ci: float, current: float, detail: str = "") -> Estimate:
    ok = value > 0 and math.isfinite(value) and math.isfinite(ci) \
        and abs(ci / value) <= GATE_REL_CI[name]
    return Estimate(name, float(value), float(ci), "ok" if ok else "wide", float(current), detail)


def _failed(name: str, current: float, exc: Exception) -> Estimate:
    return Estimate(name, math.nan, math.nan, "unidentifiable", float(current), str(exc))


def _radio(log, cur: dict[str, float]) -> tuple[Estimate, dict[str, Estimate], Estimate]:
    """100 Hz radio log: τ from the thrust steps (eq 3.11), then G1/G2 and K_cmd with it."""
    from cfindi.ident.actuator import estimate_actuator
    from cfindi.ident.effectiveness import estimate_effectiveness
    from cfindi.ident.thrust_map import estimate_thrust_map

    try:
        a = estimate_actuator(log, allow_gaps=True, acc_lpf_hz=ACC_LPF_HZ)
        tau = _gate("tau", a.tau_fit, a.tau_fit_ci95, cur["tau"],
                    f"radio log: {len(a.steps)} steps, {a.rejected} rejected; 63 % rule "
                    f"{a.tau_63 * 1e3:.1f} ms")
    except CfindiError as exc:
        tau = _failed("tau", cur["tau"], exc)
    tau_model = tau.value if tau.status == "ok" else cur["tau"]
    eff = _effectiveness(lambda: estimate_effectiveness(log, tau=tau_model, allow_gaps=True),
                         cur, f"radio log, T = {tau_model * 1e3:.1f} ms")
    try:
        k = estimate_thrust_map(log, tau=tau_model, allow_gaps=True, acc_lpf_hz=ACC_LPF_HZ)
        kc = _gate("K_cmd", k.k_cmd, k.k_cmd_ci95, cur["K_cmd"],
                   f"R² {k.r2:.3f}, hover command {k.hover_command:.0f}")
    except CfindiError as exc:
        kc = _failed("K_cmd", cur["K_cmd"], exc)
    return tau, eff, kc


def _usd(log, cur: dict[str, float]) -> tuple[Estimate, dict[str, Estimate], Estimate]:
    """500 Hz µSD log (PWM, battery, gyro, acc, RPM deck if fitted): τ from PWM -> rotor
    speed with the measured battery voltage (what the motors get), else from the thrust steps
    rebuilt from PWM; G1/G2 with the gyro's 80 Hz filter modelled and τ redrawn in the
    bootstrap; K_cmd from the motor PWM (eq 3.17)."""
    from cfindi.ident.actuator import estimate_actuator
    from cfindi.ident.effectiveness import estimate_effectiveness
    from cfindi.ident.rpm import estimate_tau_rpm, has_rpm
    from cfindi.ident.thrust_map import estimate_thrust_map

    tau_ci = None
    try:
        if has_rpm(log):
            r = estimate_tau_rpm(log, vbat_filtered=False)
            tau = _gate("tau", r.tau, r.tau_ci95, cur["tau"],
                        f"µSD log: PWM x measured battery -> RPM over {len(r.per_motor)} motors")
        else:
            a = estimate_actuator(log, allow_gaps=True, acc_lpf_hz=ACC_LPF_HZ)
            tau = _gate("tau", a.tau_fit, a.tau_fit_ci95, cur["tau"],
                        f"µSD log: {len(a.steps)} thrust steps, {a.rejected} rejected")
        tau_ci = tau.ci95 if tau.status == "ok" else None
    except CfindiError as exc:
        tau = _failed("tau", cur["tau"], exc)
    tau_model = tau.value if tau.status == "ok" else cur["tau"]
    eff = _effectiveness(lambda: estimate_effectiveness(
        log, tau=tau_model, tau_ci95=tau_ci, gyro_lpf_hz=GYRO_LPF_HZ),
        cur, f"µSD log, T = {tau_model * 1e3:.1f} ms")
    try:
        k = estimate_thrust_map(log, tau=tau_model, acc_lpf_hz=ACC_LPF_HZ)
        kc = _gate("K_cmd", k.k_cmd, k.k_cmd_ci95, cur["K_cmd"],
                   f"µSD log: R² {k.r2:.3f}, hover command {k.hover_command:.0f}")
    except CfindiError as exc:
        kc = _failed("K_cmd", cur["K_cmd"], exc)
    return tau, eff, kc


def _effectiveness(fit, cur: dict[str, float], what: str) -> dict[str, Estimate]:
    try:
        e = fit()
    except CfindiError as exc:
        return {n: _failed(n, cur[n], exc) for n in (*FN.G1, FN.G2)}
    fw, si = e.to_dict()["firmware"], e.to_dict()["si"]
    r2 = {FN.G1[0]: si["roll"]["r2"], FN.G1[1]: si["pitch"]["r2"],
          FN.G1[2]: si["yaw"]["r2"], FN.G2: si["yaw"]["r2"]}
    return {n: _gate(n, fw[n]["value"], fw[n]["ci95"], cur[n], f"R² {r2[n]:.3f}, {what}")
            for n in (*FN.G1, FN.G2)}


def estimate_all(log_paths: list[str | Path], current: dict[str, float]) -> dict[str, Estimate]:
    """Run every estimator on the identification log(s) (the newest log wins per quantity if
    several are given: re-excitation flights are appended). A µSD-deck log (recognised by its
    content) takes the 500 Hz path, a radio/CSV log the 100 Hz one. ``current``: vehicle values
    (firmware names, ``tau`` [s], ``K_cmd``)."""
    from cfindi.logs import read_log

    per: dict[str, list[Estimate]] = {}
    for path in log_paths:
        log = read_log(path)
        tau, eff, kc = (_usd if log.kind == "usdlog" else _radio)(log, dict(current))
        for est in (tau, *eff.values(), kc):
            per.setdefault(est.name, []).append(est)
    out = {n: _combine(v) for n, v in per.items()}
    if "tau" in out:
        out[ACT_TAU] = act_dyn_estimate(out["tau"])
    return out


def act_dyn_estimate(tau: Estimate) -> Estimate:
    """The actuator model in the firmware's form (:data:`ACT_TAU`, [s]) from the rotors' τ:
    τ + :data:`GYRO_LPF_DELAY_S`, same interval and status, against the same current value."""
    return Estimate(ACT_TAU, tau.value + GYRO_LPF_DELAY_S, tau.ci95, tau.status, tau.current,
                    f"rotor τ + {GYRO_LPF_DELAY_S * 1e3:.2f} ms gyro-filter delay (the "
                    f"firmware form's actuator model, uploaded as act_dyn)")


def _combine(ests: list[Estimate]) -> Estimate:
    """Several flights' estimates of one quantity: the random-effects (DerSimonian-Laird)
    mean of the usable ones. The per-flight intervals cover the noise within a flight, not the
    flight-to-flight scatter (measured: T ±0.1 % per flight, 3 % between flights); the
    between-flight variance t² = max(0, (Q - (k-1)) / (S1 - S2/S1)) from Cochran's Q is added
    to every flight's variance, so the combined 95 % half-width 1.96/sqrt(sum 1/(s_i² + t²))
    covers both (t² = 0: the inverse-variance mean). None usable: the newest estimate."""
    ok = [e for e in ests if e.status == "ok"]
    if len(ok) < 2:
        return ok[-1] if ok else ests[-1]
    var = [(e.ci95 / 1.96) ** 2 for e in ok]
    w = [1.0 / v for v in var]
    s1, s2 = sum(w), sum(x * x for x in w)
    mean = sum(wi * e.value for wi, e in zip(w, ok)) / s1
    q = sum(wi * (e.value - mean) ** 2 for wi, e in zip(w, ok))
    t2 = max(0.0, (q - (len(ok) - 1)) / (s1 - s2 / s1))
    ws = [1.0 / (v + t2) for v in var]
    value = sum(wi * e.value for wi, e in zip(ws, ok)) / sum(ws)
    ci = 1.96 / math.sqrt(sum(ws))
    detail = (f"{len(ok)} flights combined (random effects, between-flight sd "
              f"{math.sqrt(t2):.2g}: " + ", ".join(f"{e.value:.5g} ± {e.ci95:.2g}" for e in ok)
              + f"); {ok[-1].detail}")
    return _gate(ok[-1].name, value, ci, ok[-1].current, detail)


def fw_updates(est: dict[str, Estimate]) -> dict[str, float]:
    """Firmware parameter values to upload (only significant, identifiable estimates); act_dyn
    from the rotors' τ in the firmware's form (:func:`act_dyn_estimate`)."""
    from cfindi.ident.signals import alpha_from_tau

    up: dict[str, float] = {}
    for n in (*FN.G1, FN.G2):
        if n in est and est[n].significant:
            up[n] = est[n].value
    t = act_dyn_estimate(est["tau"]) if "tau" in est else None
    if t is not None and t.significant:
        for n in FN.ACT_DYN:
            up[n] = float(alpha_from_tau(t.value))
    return up


def needs_reexcitation(est: dict[str, Estimate]) -> list[str]:
    """Quantities whose interval is too wide or that failed (candidates for another flight),
    and G1 estimates wider than :data:`REFINE_REL_CI` (one more flight narrows them)."""
    return [n for n, e in est.items()
            if e.status != "ok" or e.rel_ci > REFINE_REL_CI.get(n, math.inf)]
