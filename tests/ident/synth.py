"""Synthetic flight logs from known linear models (fast unit tests of the estimator cores)."""
from __future__ import annotations

import numpy as np

from cfindi import frames
from cfindi.ident.synthlog import doublets as random_doublets
from cfindi.ident.synthlog import lag
from cfindi.logs import FlightLog, LogMeta

G = 9.81


def linear_log(*, g1=(0.0072, 0.0070, 0.00175), g2=2.9e-5, tau=0.0617, k_cmd=2.526e-4,
               rate=500.0, duration=20.0, gyro_std=3.9e-3, acc_std=0.027, seed=0,
               thrust_steps=True) -> FlightLog:
    """Open-loop linear vehicle: ω̇ = g1·u_a (+ G2·u̇_a yaw), f = K·T_a; firmware-named columns."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / rate
    n = int(duration * rate)
    t = np.arange(n) * dt
    u = np.column_stack([random_doublets(rng, n, 800.0) for _ in range(3)])
    ua = lag(u, tau, dt)
    wd = np.asarray(g1) * ua
    wd[:, 2] += g2 * np.gradient(ua[:, 2], dt)
    w = np.cumsum(wd, axis=0) * dt + rng.normal(size=(n, 3)) * gyro_std
    hover = G / k_cmd
    T = np.full(n, hover)
    if thrust_steps:
        k = int(1.0 * rate)
        sign = 1.0
        while k < n - int(0.5 * rate):
            T[k:k + int(0.4 * rate)] = hover + sign * 2500.0
            k += int(0.8 * rate)
            sign = -sign
    f = k_cmd * lag(T, tau, dt)
    acc = np.column_stack([np.zeros(n), np.zeros(n), f / G]) + rng.normal(size=(n, 3)) * acc_std / G
    g = frames.frd_to_gyro_fw(w)
    cols = {"gyro.x": g[:, 0], "gyro.y": g[:, 1], "gyro.z": g[:, 2],
            "acc.x": acc[:, 0], "acc.y": acc[:, 1], "acc.z": acc[:, 2],
            "ctrlINDI.cmd_roll": u[:, 0], "ctrlINDI.cmd_pitch": u[:, 1],
            "ctrlINDI.cmd_yaw": u[:, 2], "ctrlINDI.cmd_thrust": T}
    meta = LogMeta(source="synthetic", rate_hz=rate,
                   truth={"g1": list(g1), "g2_si": g2, "tau": tau, "k_cmd": k_cmd})
    return FlightLog(t, cols, meta)
