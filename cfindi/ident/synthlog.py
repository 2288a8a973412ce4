"""Seeded synthetic logs in the shape of real Crazyflie µSD logs, with known truth.

"Brushed CF2.1 with RPM deck, PWM only, 500 Hz": the columns a real ``fixedFrequency`` event
holds (``gyro.*`` [deg/s], ``acc.*`` [g], ``pwm.m*_pwm`` after the firmware's legacy mixer and
battery compensation (cfindi.fw.power), ``pm.vbatMV`` sagging 3.6 → 3.25 V, ``rpm.m*``), no
command columns, 1-4 runs of 5-7 dropped records, firmware integer types. The plant is linear
in the actuator state so the truth is exact: per motor the mixer command lags with τ (the
rotor), ω̇ = G1·u_a + G2·u̇_a + d (d an AR(1) disturbance: coloured residuals), f = K·T_a,
rotor speed ∝ √command lagged with τ. Used by the tests, the coverage study and the bench.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cfindi import frames
from cfindi.fw import ident_names as FN
from cfindi.fw.power import battery_compensate, mix_legacy
from cfindi.ident.motors import firmware_vbat_filter
from cfindi.logs import FlightLog, LogBlock, LogMeta

G = 9.81


@dataclass(frozen=True)
class SynthTruth:
    """True values of a synthetic log (firmware units: G1 per motor unit, G2 SI per unit/s)."""

    g1: tuple[float, float, float] = (0.0072, 0.0070, 0.0018)
    g2_si: float = 2.9e-5
    tau: float = 0.08
    k_cmd: float = G / (47000.0 * 0.62)   #: hover command balances gravity (3.367e-4)
    rpm_per_sqrt_cmd: float = 95.0


#: sensor low-passes of the firmware [Hz] (gyro, acc); the CLI models them for firmware logs
SENSOR_LPF_HZ = (80.0, 30.0)


def _lpf(x: np.ndarray, fc: float, rate: float) -> np.ndarray:
    from cfindi.control.filters import butterworth2_fw_coeffs, lowpass2_filter

    x = np.asarray(x, dtype=float)
    return lowpass2_filter(butterworth2_fw_coeffs(fc, 1.0 / rate), x - x[:1]) + x[:1]


def lag(u: np.ndarray, tau: float, dt: float) -> np.ndarray:
    """Exact first-order lag ``tau`` [s] of a piecewise-constant (ZOH) command sampled every
    ``dt`` [s], started at ``u[0]``."""
    a = 1.0 - np.exp(-dt / tau)
    y = np.empty_like(u)
    y[0] = u[0]
    for k in range(1, u.shape[0]):
        y[k] = y[k - 1] + a * (u[k - 1] - y[k - 1])
    return y


def doublets(rng: np.random.Generator, n: int, amp: float, lo: int = 50,
             hi: int = 250) -> np.ndarray:
    """``n`` samples of random steps: levels N(0, amp²) held for ``lo..hi`` samples each."""
    u = np.zeros(n)
    k = 0
    while k < n:
        L = int(rng.integers(lo, hi))
        u[k:k + L] = rng.normal() * amp
        k += L
    return u


def real_shaped_log(seed: int = 0, *, duration: float = 30.0, rate: float = 500.0,
                    truth: SynthTruth = SynthTruth(), n_drops: tuple[int, int] = (1, 4),
                    gyro_std_dps: float = 0.25, acc_std_g: float = 0.003,
                    rpm_std: float = 60.0, dist_std: float = 0.4, dist_tau: float = 0.2,
                    faults: tuple[str, ...] = ()) -> tuple[FlightLog, dict[str, float]]:
    """(log, truth dict) of one seeded flight. ``faults``: ``"vbat_stuck"``, ``"rpm_fraction"``
    (rpm.m3 reads 40 %), ``"early_hole"`` (60 ms missing after 0.1 s)."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / rate
    n = int(duration * rate)
    t = np.arange(n) * dt
    hover = 47000.0 * 0.62                        # mixer command at hover (before battery comp)
    rpy = np.column_stack([doublets(rng, n, 900.0, 60, 300), doublets(rng, n, 900.0, 60, 300),
                           doublets(rng, n, 1800.0, 60, 300)])
    thrust = hover + doublets(rng, n, 1200.0, 200, 600)
    vbat = 3.6 - 0.35 * t / duration + rng.normal(size=n) * 0.004
    vmv = np.round(vbat * 1000.0)
    vf = firmware_vbat_filter(t, vmv / 1000.0)
    m = mix_legacy(thrust, rpy[:, 0], rpy[:, 1], rpy[:, 2]).astype(float)   # (n, 4)
    pwm = battery_compensate(m, vf[:, None]).astype(float)
    # actual actuator state: the realised mixer commands (quantised as the firmware does) lagged
    from cfindi.ident.motors import invert_battery_comp, invert_mixer

    c_real = invert_mixer(invert_battery_comp(pwm, vf[:, None]))             # T, r, p, y
    ua = np.column_stack([lag(c_real[:, k], truth.tau, dt) for k in range(4)])
    d = np.zeros((n, 3))
    phi = np.exp(-dt / dist_tau)
    e = rng.normal(size=(n, 3)) * dist_std * np.sqrt(1 - phi * phi)
    for k in range(1, n):
        d[k] = phi * d[k - 1] + e[k]
    wd = np.asarray(truth.g1) * ua[:, 1:4] + d
    wd[:, 2] += truth.g2_si * np.gradient(ua[:, 3], dt)
    # trapezoidal integration (a rectangle rule would advance ω by half a sample, which the
    # G2·u̇ term absorbs as a ~+6 % bias)
    w = np.concatenate([np.zeros((1, 3)), np.cumsum(0.5 * (wd[1:] + wd[:-1]) * dt, axis=0)])
    # the firmware's sensor low-passes (lpf2p: gyro 80 Hz, acc 30 Hz), then the noise
    w = _lpf(w, SENSOR_LPF_HZ[0], rate)
    gyro = frames.frd_to_gyro_fw(w) + rng.normal(size=(n, 3)) * gyro_std_dps
    f = _lpf(truth.k_cmd * ua[:, 0], SENSOR_LPF_HZ[1], rate)
    acc = np.column_stack([rng.normal(size=n) * acc_std_g, rng.normal(size=n) * acc_std_g,
                           f / G + rng.normal(size=n) * acc_std_g])
    cm = invert_battery_comp(pwm, vf[:, None])
    rpm = np.column_stack([lag(truth.rpm_per_sqrt_cmd * np.sqrt(cm[:, k]), truth.tau, dt)
                           for k in range(4)]) + rng.normal(size=(n, 4)) * rpm_std
    if "rpm_fraction" in faults:
        rpm[:, 2] *= 0.4
    if "vbat_stuck" in faults:
        vmv[:] = vmv[0]
    cols = {**{n_: gyro[:, i] for i, n_ in enumerate(FN.GYRO)},
            **{n_: acc[:, i] for i, n_ in enumerate(FN.ACC_BODY)},
            **{n_: pwm[:, i] for i, n_ in enumerate(FN.PWM)},
            FN.VBAT_MV: vmv,
            **{n_: np.round(rpm[:, i]) for i, n_ in enumerate(FN.RPM)}}
    keep = np.ones(n, dtype=bool)
    for _ in range(int(rng.integers(n_drops[0], n_drops[1] + 1))):
        k0 = int(rng.integers(int(2 * rate), n - int(2 * rate)))
        keep[k0:k0 + int(rng.integers(5, 8))] = False
    if "early_hole" in faults:
        keep[int(0.1 * rate):int(0.16 * rate)] = False
    meta = LogMeta(source="synthetic real-shaped (cfindi.ident.synthlog)",
                   blocks=[LogBlock(FN.USD_FIXED_EVENT, 1000.0 / rate, tuple(cols))],
                   units={"time": "s"})
    log = FlightLog(t[keep], {k: v[keep] for k, v in cols.items()}, meta)
    tr = {FN.G1[0]: truth.g1[0], FN.G1[1]: truth.g1[1], FN.G1[2]: truth.g1[2],
          "G2_si": truth.g2_si, FN.G2: truth.g2_si * 500.0, "tau": truth.tau,
          "K_cmd": truth.k_cmd}
    return log, tr


#: firmware struct codes of the real-shaped columns (as the firmware types them)
USD_TYPES = {**{n: "f" for n in FN.GYRO + FN.ACC_BODY}, **{n: "I" for n in FN.PWM},
             FN.VBAT_MV: "H", **{n: "H" for n in FN.RPM}}


def to_real_shape(log: FlightLog, seed: int = 0, n_drops: tuple[int, int] = (1, 4)) -> FlightLog:
    """A simulator/mock log cut down to what a real µSD log holds: gyro, acc, motor PWM and the
    battery in mV (uint16), no command columns, plus 1-4 runs of 5-7 dropped records."""
    rng = np.random.default_rng(seed)
    keep_cols = [n for n in FN.GYRO + FN.ACC_BODY + FN.MOTOR + FN.PWM + FN.RPM if n in log]
    cols = {n: log[n] for n in keep_cols}
    if FN.VBAT in log:
        cols[FN.VBAT_MV] = np.round(log[FN.VBAT] * 1000.0)
    n = len(log)
    keep = np.ones(n, dtype=bool)
    rate = log.rate_hz
    for _ in range(int(rng.integers(n_drops[0], n_drops[1] + 1))):
        k0 = int(rng.integers(int(2 * rate), n - int(2 * rate)))
        keep[k0:k0 + int(rng.integers(5, 8))] = False
    meta = LogMeta(source=f"{log.meta.source} in the real shape (cfindi.ident.synthlog)",
                   params={}, units={"time": "s"})
    return FlightLog(log.time[keep], {k: v[keep] for k, v in cols.items()}, meta, log.path,
                     log.kind, log.truncated)
