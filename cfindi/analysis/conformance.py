"""Inner-loop model conformance: does the flown INDI follow its designed response ν -> Ω̇?

With the parameters in force, the firmware's roll/pitch loop (yaw: see inner_conformance) is (cfindi.analysis.loops)
Ω̇ = K·A·ν/(1 − H·A' + K·H·M·A) + ... with K = g1_true/g1_model; the controller's own measurement
is ``ctrlINDI.rate_d[i]`` = H·M·Ω̇ (backward difference of the filtered gyro, M ≈ (1 + z⁻¹)/2: the
mean angular acceleration over the last step). Driving this loop with the logged virtual input
``ctrlINDI.ang_accel_ref_*`` and fitting K (1-D, bounded Brent) to the logged ``rate_d`` gives an
independent closed-loop check of the uploaded effectiveness: K̂ ≈ 1 means g1 is right, otherwise
g1_true ≈ K̂·g1_model. Also reported: the conformance NRMSE
= RMS(measured − predicted)/RMS(measured)
at K = 1 (the designed loop) and at K̂. The floor (≈ 7 % for the cf21 plant even without sensor
noise) comes from what the linear loop leaves out: PWM quantisation, int16 truncation, the
quadratic rotor map, inertia cross-coupling.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from cfindi.analysis.loops import first_order, indi_loop, lowpass
from cfindi.analysis.tf import Tf
from cfindi.control.filters import actuator_alpha, butterworth2_fw_coeffs
from cfindi.errors import EstimationError, LogFormatError
from cfindi.fw import ident_names as FN
from cfindi.ident.signals import FW_ACT_DYN_DEFAULT, FW_RATE_HZ, tau_from_alpha
from cfindi.logs import FlightLog

AXES = ("p", "q", "r")


@dataclass
class AxisConformance:
    """K̂ (true/model effectiveness) and conformance errors of one axis."""

    axis: str
    k_hat: float
    nrmse_designed: float     #: at K = 1
    nrmse_fitted: float       #: at K = K̂
    g1_model: float
    g1_suggested: float       #: K̂·g1_model (yaw: only meaningful if g2 is right)
    nrmse_candidate: float = float("nan")   #: with K(z) from candidate parameters


def _decimate(log: FlightLog, cols: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Samples of the INDI ticks: the firmware logs at 1 kHz what changes at 500 Hz."""
    log.require(cols, purpose="inner-loop conformance")
    t = log.time
    X = np.column_stack([log[c] for c in cols])
    if not np.all(np.isfinite(X)):
        raise LogFormatError(f"{log.path or 'log'}: NaN in {cols}; need a dense 500 Hz+ log")
    ratio = int(round(log.rate_hz / FW_RATE_HZ))
    if ratio < 1:
        raise EstimationError(f"log rate {log.rate_hz:.0f} Hz is below the INDI rate "
                              f"({FW_RATE_HZ:.0f} Hz): conformance needs every INDI step")
    if ratio > 1:
        ch = np.abs(np.diff(X[:, 0])) > 0
        phase = int(np.argmax([ch[p::ratio].sum() for p in range(ratio)])) + 1
        t, X = t[phase % ratio::ratio], X[phase % ratio::ratio]
    return t, X


def _effectiveness(g1: float, g2: float, dt: float) -> Tf:
    """E(z) = g1 + g2·(1 − z⁻¹): the firmware's yaw model (g2 per 2 ms change of the command)."""
    return Tf(np.array([g1 + g2, -g2]), np.array([1.0]), dt)


def inner_conformance(log: FlightLog, *, tau: float | None = None, trim_s: float = 1.0,
                      k_bounds: tuple[float, float] = (0.3, 3.0),
                      candidate: dict[str, float] | None = None) -> list[AxisConformance]:
    """K̂ and conformance per axis (roll, pitch, yaw) from a firmware-INDI log.

    ``tau`` is the true actuator time constant (default: the sidecar truth or, failing that,
    the model's own act_dyn, i.e. assuming the actuator model is right). For yaw the
    effectiveness in force is E_m(z) = g1_r + g2·(1 − z⁻¹) and K is the ratio of the true to
    that E (a scalar K̂ scales both). ``candidate`` (firmware names, e.g. identified values)
    gives K(z) = E_candidate/E_m: ``nrmse_candidate`` says how well those parameters explain
    this flight, without flying them.
    """
    prm = log.meta.params
    dt = 1.0 / FW_RATE_HZ
    cut = float(prm.get(FN.FILT_CUTOFF, 8.0))
    H = lowpass(butterworth2_fw_coeffs(cut, dt), dt)
    M = Tf(np.array([0.5, 0.5]), np.array([1.0]), dt)
    out = []
    for i, ax in enumerate(AXES):
        nu_c, m_c = FN.NU[i], FN.RATE_D[i]
        t, X = _decimate(log, [nu_c, m_c])
        keep = t >= t[0] + trim_s
        if keep.sum() < 2.0 * FW_RATE_HZ:
            raise EstimationError("log too short for inner-loop conformance (need > 2 s)")
        alpha = float(prm.get(FN.ACT_DYN[i], FW_ACT_DYN_DEFAULT))
        tau_true = tau if tau is not None else float(log.meta.truth.get("tau",
                                                                         tau_from_alpha(alpha)))
        A = first_order(alpha, dt)
        P = first_order(actuator_alpha(tau_true, dt), dt)
        nu, meas = X[:, 0], X[:, 1]
        rms = float(np.sqrt(np.mean(meas[keep] ** 2)))
        if rms == 0.0:
            raise EstimationError(f"no angular acceleration on axis {ax} (no excitation)")

        def err(K: float | Tf) -> float:
            pred = (H * M * indi_loop(P, H, H * A, K, M).ref).lsim(nu)
            return float(np.sqrt(np.mean((meas[keep] - pred[keep]) ** 2)) / rms)

        sol = minimize_scalar(err, bounds=k_bounds, method="bounded", options={"xatol": 1e-3})
        g1 = float(prm.get(FN.G1[i], float("nan")))
        nrmse_c = float("nan")
        if candidate and FN.G1[i] in candidate:
            g2m = float(prm.get(FN.G2, 0.0)) if ax == "r" else 0.0
            g2c = float(candidate.get(FN.G2, g2m)) if ax == "r" else 0.0
            Kz = (_effectiveness(float(candidate[FN.G1[i]]), g2c, dt)
                  * _effectiveness(g1, g2m, dt).inv())
            nrmse_c = err(Kz)
        out.append(AxisConformance(ax, float(sol.x), err(1.0), float(sol.fun), g1,
                                   float(sol.x) * g1, nrmse_c))
    return out
