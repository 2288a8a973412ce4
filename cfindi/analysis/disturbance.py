"""Disturbance rejection of the vertical axis: measured vs predicted vs reference (Fig 4-2).

The prediction is the thesis' method: the derived closed loop (:mod:`cfindi.analysis.loops`) is
driven by the *logged* reference acceleration v̇_ref and the known disturbance
d(t) = g·m_r(t)/(m + m_r(t)) (NED, down), with the effectiveness ratio
K(t) = K0·m/(m + m_r(t)) (K0 = true/modelled thrust map, 1 for a perfect model). The loop is
run sample by sample so K may change when the mass is attached or removed.

Measured acceleration: the NED vertical kinematic acceleration from the accelerometer
(``acc.*`` [g FLU]) rotated with the attitude estimate, plus g; its H-filtered version is the
controller's own ``posCtrlIndi.accFT_z`` (firmware form) or ``sim.ctrl.acc_f_z`` (thesis form)
when logged, else H is applied here.

Figures of merit per event (attach/detach): NRMSE = RMS(measured_f − predicted_f)/|d| over
[t_e − 0.2 s, t_e + 1.5 s] (also for the unfiltered signals), and the recovery time: time after
t_e until |measured_f − H·v̇_ref| stays below 10 % of |d| (the logged reference is filtered with
the same H so that its sensor noise, amplified by the velocity gain, does not count).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cfindi import frames
from cfindi.analysis.loops import AxisModel, recovery_time, simulate_axis
from cfindi.control.filters import actuator_alpha
from cfindi.errors import EstimationError, LogFormatError
from cfindi.fw import ident_names as FN
from cfindi.logs import FlightLog

REF_COLUMNS = (FN.ACC_REF_Z, FN.SIM_ACC_REF_Z)
FILT_COLUMNS = (FN.ACC_FT_Z, FN.SIM_ACC_F_Z)
ATT_COLUMNS = FN.RPY
ACC_COLUMNS = FN.ACC_BODY
G = 9.81


@dataclass
class EventFit:
    """Figures of one disturbance event."""

    t: float
    kind: str
    d: float                  #: disturbance step [m/s^2], NED (+ down)
    nrmse: float              #: filtered measured vs predicted, / |d|
    nrmse_raw: float          #: unfiltered measured vs predicted
    recovery_s: float         #: measured (filtered) back within 10 % |d| of v̇_ref
    recovery_pred_s: float    #: same for the prediction
    peak: float               #: largest |measured_f − v̇_ref| after the event [m/s^2]


@dataclass
class DisturbanceResult:
    """Per-event figures, the model used and the curves (for the figure)."""

    events: list[EventFit]
    model: AxisModel
    K0: float
    vehicle_mass: float
    t: np.ndarray = field(repr=False)
    measured: np.ndarray = field(repr=False)
    measured_f: np.ndarray = field(repr=False)
    predicted: np.ndarray = field(repr=False)
    predicted_f: np.ndarray = field(repr=False)
    reference: np.ndarray = field(repr=False)

    @property
    def nrmse(self) -> float:
        """Worst event NRMSE (filtered)."""
        return float(max(e.nrmse for e in self.events))

    def to_dict(self) -> dict:
        m = self.model
        return {"analysis": "disturbance", "vehicle_mass_kg": self.vehicle_mass, "K0": self.K0,
                "model": {"rate_hz": m.rate_hz, "tau_true_s": m.tau_true,
                          "alpha_model": m.alpha_model, "filter_hz": m.filt_hz, "wn": m.wn,
                          "zeta": m.zeta},
                "nrmse_max": self.nrmse,
                "events": [e.__dict__ for e in self.events],
                "definitions": {"nrmse": "RMS(meas_f - pred_f)/|d| over [t-0.2, t+1.5] s",
                                "recovery_s": "time until |meas_f - H acc_ref| < 0.1|d| for good"}}


def vertical_acceleration(log: FlightLog, t: np.ndarray) -> np.ndarray:
    """NED vertical kinematic acceleration [m/s^2] from acc.* and the attitude estimate."""
    from cfindi.dynamics.rotations import euler_to_quat, quat_to_rotmat

    cols = list(ACC_COLUMNS) + list(ATT_COLUMNS)
    log.require(cols, purpose="vertical acceleration")
    X = np.column_stack([np.interp(t, *log.series(c)) for c in cols])
    f = frames.acc_fw_to_frd(X[:, 0:3], G)
    eul = frames.fw_attitude_to_ned(X[:, 3], X[:, 4], X[:, 5])
    R = quat_to_rotmat(euler_to_quat(np.asarray(eul)))
    return np.einsum("nj,nj->n", R[:, 2, :], f) + G


def model_from_log(log: FlightLog, *, tau: float | None = None) -> tuple[AxisModel, float, float]:
    """(AxisModel, K0, vehicle mass) from the sidecar (simulated or annotated flights)."""
    veh = {**(log.meta.truth.get("vehicle") or {}), **log.meta.vehicle}
    ctrl = log.meta.controller
    mass = veh.get("mass")
    if mass is None:
        raise LogFormatError(f"{log.path or 'log'}: vehicle mass unknown (sidecar 'vehicle.mass'); "
                             f"pass --vehicle-mass")
    tau_true = tau if tau is not None else log.meta.truth.get("tau", veh.get("motor_tau"))
    gains = ctrl.get("gains")
    if not gains and str(ctrl.get("name", "")).startswith("thesis"):
        import dataclasses

        from cfindi.control.gains import load_gains

        gains = dataclasses.asdict(load_gains("thesis"))
    if gains:   # thesis-form controller with its own model
        rate = float(gains.get("outer_rate_hz", 500.0))
        model_tau = float(ctrl.get("model", {}).get("motor_tau", tau_true or 0.0617))
        model_mass = float(ctrl.get("model", {}).get("mass", mass))
        m = AxisModel(rate_hz=rate, tau_true=float(tau_true or model_tau),
                      alpha_model=actuator_alpha(model_tau, 1.0 / rate), filt_hz=None,
                      wn=float(gains["filter_wn"]), zeta=float(gains["filter_zeta"]))
        return m, model_mass / float(mass), float(mass)
    # firmware form: 8 Hz Butterworth, α = 0.03149, K_thr
    from cfindi.fw import names as fwn

    mm = veh.get("motor_map") or {}
    from cfindi.dynamics.actuators import CMD_MAX

    k_true = 4.0 * float(mm.get("cmd_thrust_max", fwn.THRUST_MAX_N)) / CMD_MAX / float(mass)
    m = AxisModel(rate_hz=float(fwn.ATTITUDE_RATE),
                  tau_true=float(tau_true if tau_true else
                                 1.0 / (500 * -np.log(1 - fwn.ALPHA_POS))),
                  alpha_model=float(fwn.ALPHA_POS), filt_hz=float(fwn.POSITION_INDI_FILT_CUTOFF))
    return m, k_true / float(fwn.K_THR), float(mass)


def _mass_schedule(log: FlightLog, t: np.ndarray, mass_kg: float | None,
                   t_on: float | None, t_off: float | None) -> np.ndarray:
    if t_on is not None:
        if mass_kg is None:
            raise EstimationError("--t-on needs --mass")
        m = np.where(t > t_on + 1e-9, mass_kg, 0.0)
        if t_off is not None:
            m[t > t_off + 1e-9] = 0.0
        return m
    ev = [e for e in log.events() if e.get("kind") in ("mass_attach", "mass_detach",
                                                       "mass_remove")]
    if not ev:
        raise EstimationError(f"{log.path or 'log'}: no mass_attach/mass_remove events in the "
                              f"sidecar; give --mass and --t-on [--t-off]")
    m = np.zeros_like(t)
    total = 0.0
    for e in ev:
        total += float(e.get("mass_kg", 0.0)) * (1.0 if e["kind"] == "mass_attach" else -1.0)
        m[t > float(e["t"]) + 1e-9] = max(total, 0.0)   # seen by samples after the event
    return m


def analyze_disturbance(log: FlightLog, *, model: AxisModel | None = None, K0: float | None = None,
                        vehicle_mass: float | None = None, mass_kg: float | None = None,
                        t_on: float | None = None, t_off: float | None = None,
                        tau: float | None = None, ref_column: str | None = None,
                        window_s: float = 1.5, band: float = 0.1) -> DisturbanceResult:
    """Compare the measured vertical acceleration after mass steps with the derived loop."""
    if vehicle_mass is not None:
        log.meta.vehicle["mass"] = float(vehicle_mass)
    if model is None or K0 is None or vehicle_mass is None:
        m_auto, k_auto, mass_auto = model_from_log(log, tau=tau)
        model = model or m_auto
        K0 = k_auto if K0 is None else K0
        vehicle_mass = mass_auto if vehicle_mass is None else vehicle_mass
    K0 = float(K0)
    mass = float(vehicle_mass)
    refc = ref_column or log.first_present(*REF_COLUMNS)
    if refc is None:
        raise LogFormatError(f"{log.path or 'log'}: no reference-acceleration column; need one "
                             f"of {', '.join(REF_COLUMNS)} (or --ref-column)")
    t, X = log.uniform([refc, FN.ACC_BODY[2]], model.rate_hz)
    nu = X[:, 0]
    a = vertical_acceleration(log, t)
    fc = log.first_present(*FILT_COLUMNS)
    m_r = _mass_schedule(log, t, mass_kg, t_on, t_off)
    changes = np.flatnonzero(np.diff(m_r) != 0) + 1
    if changes.size == 0:
        raise EstimationError("the mass never changes inside the log")
    if t[changes[0]] - t[0] < 0.3:
        raise EstimationError("need at least 0.3 s of hover before the first mass step")
    d = G * m_r / (mass + m_r)
    K = K0 * mass / (mass + m_r)
    k0 = max(0, changes[0] - int(0.3 * model.rate_hz))
    sl = slice(k0, None)
    nu0 = float(np.mean(nu[k0:changes[0]]))
    y, yf = simulate_axis(model, nu[sl] - nu0, d[sl], K[sl])
    off = float(np.mean(a[k0:changes[0]]))
    y, yf = y + off, yf + off
    if fc:
        af = np.interp(t, *log.series(fc))[sl]
    else:
        af = model.filter_measurement(a[sl])
    tt, aa, nn = t[sl], a[sl], nu[sl]
    nf = model.filter_measurement(nn)   # reference at the same bandwidth as the measurement
    events = []
    for k in changes:
        te = float(t[k])
        dstep = float(d[k] - d[k - 1])
        w = (tt >= te - 0.2) & (tt <= te + window_s)
        scale = abs(dstep)
        nr = float(np.sqrt(np.mean((af[w] - yf[w]) ** 2)) / scale)
        nr_raw = float(np.sqrt(np.mean((aa[w] - y[w]) ** 2)) / scale)
        wr = (tt >= te) & (tt <= te + window_s)
        rec = recovery_time(tt[wr], af[wr] - nf[wr], te, band * scale)
        rec_p = recovery_time(tt[wr], yf[wr] - nf[wr], te, band * scale)
        peak = float(np.max(np.abs(af[wr] - nf[wr])))
        events.append(EventFit(te, "attach" if dstep > 0 else "detach", dstep, nr, nr_raw, rec,
                               rec_p, peak))
    return DisturbanceResult(events, model, K0, mass, tt, aa, af, y, yf, nn)


def plot_disturbance(res: DisturbanceResult, path: str | Path, *, margin_s: float = 0.5) -> Path:
    """Fig 4-2: measured (filtered and raw), predicted and reference vertical acceleration."""
    from cfindi.plotting import Curve, Panel, save_figure

    t0 = res.events[0].t - margin_s
    t1 = res.events[-1].t + 2.0
    w = (res.t >= t0) & (res.t <= t1)
    t = res.t[w]
    panels = [Panel([Curve(t, res.measured[w], "measured (raw)", color="#BBBBBB", width=1.0),
                     Curve(t, res.measured_f[w], "measured, filtered H"),
                     Curve(t, res.predicted_f[w], "predicted (derived loop)", dashed=True),
                     Curve(t, res.reference[w], "reference v̇_ref")],
                    ylabel="v̇_z NED [m/s²]",
                    title="Vertical acceleration with a mass disturbance (cf. thesis Fig 4-2); "
                          + ", ".join(f"{e.kind} t={e.t:.2f} s NRMSE {100 * e.nrmse:.1f} %"
                                      for e in res.events))]
    return save_figure(path, panels)
