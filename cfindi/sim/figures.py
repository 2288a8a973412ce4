"""PNG figures equivalent to the thesis' simulation figures (cfindi.plotting, pyqtgraph offscreen).

* Fig 3-2 (``outer``): x position, velocity and acceleration, reference vs response;
* Fig 3-3 (``inner``): pitch, pitch rate and pitch angular acceleration, reference vs response;
* Fig 3-4 (``gyro``): x position and pitch with and without rotor gyroscopic effects;
* Fig 4-2 (``disturbance``): vertical acceleration measured/true vs reference, altitude, mass;
* ``montecarlo``: x responses of all vehicles and the nominal reference.
Axis labels in SI units; angles in degrees for readability (converted here, display only).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from cfindi.plotting import Curve, Panel, save_figure
from cfindi.sim.result import SimResult


def _c(res: SimResult, name: str) -> np.ndarray | None:
    return controller_signal(res, name)


def controller_signal(res: SimResult, name: str) -> np.ndarray | None:
    """A controller signal by its thesis-form name, or the firmware-form equivalent
    (cfindi.fw.sim_names); None when the controller does not provide it."""
    from cfindi.fw.sim_names import SIGNAL_ALIASES

    v = res.ctrl.get(name)
    if v is None and name in SIGNAL_ALIASES:
        v = res.ctrl.get(SIGNAL_ALIASES[name])
    return None if v is None else np.asarray(v, dtype=float)


def fig_outer(res: SimResult, path: Path) -> Path:
    """Thesis Fig 3-2: outer-loop response to the x steps."""
    t = res.t
    vref, aref = _c(res, "vel_ref_x"), _c(res, "acc_ref_x")
    p1 = [Curve(t, res.ref[:, 0], "x reference"), Curve(t, res.pos[:, 0], "x")]
    p2 = [Curve(t, res.vel[:, 0], "v_x")]
    if vref is not None:
        p2.insert(0, Curve(t, vref, "v_x reference (K_xi e_x)"))
    p3 = [Curve(t, res.acc[:, 0], "a_x (true)")]
    if aref is not None:
        p3.insert(0, Curve(t, aref, "a_x reference (nu)"))
    return save_figure(path, [Panel(p1, ylabel="x [m]"), Panel(p2, ylabel="v_x [m/s]"),
                              Panel(p3, ylabel="a_x [m/s^2]")],
                       title=f"Outer loop, x steps ({res.info.get('vehicle')}, {res.info.get('controller')})")


def fig_inner(res: SimResult, path: Path) -> Path:
    """Thesis Fig 3-3: inner-loop response (pitch, pitch rate, pitch angular acceleration)."""
    t = res.t
    pitch = np.degrees(res.euler[:, 1])
    p1 = [Curve(t, pitch, "pitch")]
    cmd = _c(res, "pitch_cmd")
    if cmd is not None:
        p1.insert(0, Curve(t, np.degrees(cmd), "pitch command (outer loop)"))
    p2 = [Curve(t, np.degrees(res.rates[:, 1]), "q")]
    qref = _c(res, "rate_ref_q")
    if qref is not None:
        p2.insert(0, Curve(t, np.degrees(qref), "q reference"))
    qdot = np.gradient(res.rates[:, 1], t) if t.size > 1 else res.rates[:, 1]
    p3 = [Curve(t, qdot, "dq/dt (true)")]
    nu = _c(res, "nu_q")
    if nu is not None:
        p3.insert(0, Curve(t, nu, "nu_q (reference)"))
    return save_figure(path, [Panel(p1, ylabel="pitch [deg]"), Panel(p2, ylabel="q [deg/s]"),
                              Panel(p3, ylabel="dq/dt [rad/s^2]")], title="Inner loop, pitch axis")


def fig_gyro(res_on: SimResult, res_off: SimResult, path: Path) -> Path:
    """Thesis Fig 3-4: with / without rotor gyroscopic effects."""
    t = res_on.t
    return save_figure(path, [
        Panel([Curve(t, res_on.ref[:, 0], "x reference", dashed=True),
               Curve(t, res_on.pos[:, 0], "x, with rotor gyro"),
               Curve(res_off.t, res_off.pos[:, 0], "x, without", dashed=True)], ylabel="x [m]"),
        Panel([Curve(t, np.degrees(res_on.euler[:, 1]), "pitch, with"),
               Curve(res_off.t, np.degrees(res_off.euler[:, 1]), "pitch, without", dashed=True)],
              ylabel="pitch [deg]"),
        Panel([Curve(t, res_on.pos[:, 0] - res_off.pos[:len(t), 0], "x difference")],
              ylabel="delta x [m]")], title="Rotor gyroscopic effect (with vs without)")


def fig_disturbance(res: SimResult, path: Path) -> Path:
    """Thesis Fig 4-2: vertical acceleration under a 5 g mass step."""
    t = res.t
    from cfindi.dynamics.rotations import quat_to_rotmat

    g = float(res.info.get("gravity", 9.81))
    a_meas = np.einsum("nij,nj->ni", quat_to_rotmat(res.meas[:, 6:10]), res.meas[:, 13:16])
    a_meas[:, 2] += g
    p1 = [Curve(t, -a_meas[:, 2], "measured (accelerometer)", width=1.0),
          Curve(t, -res.acc[:, 2], "true")]
    aref = _c(res, "acc_ref_z")
    if aref is not None:
        p1.insert(0, Curve(t, -aref, "reference"))
    return save_figure(path, [
        Panel(p1, ylabel="vertical acc. (up) [m/s^2]"),
        Panel([Curve(t, -res.ref[:, 2], "altitude reference", dashed=True),
               Curve(t, -res.pos[:, 2], "altitude")], ylabel="altitude [m]"),
        Panel([Curve(t, res.dist[:, 6] * 1000.0, "extra mass")], ylabel="mass [g]")],
        title="Disturbance rejection: 5 g at the CG")


def fig_montecarlo(res: SimResult, path: Path, max_curves: int = 60) -> Path:
    """x step responses of the Monte Carlo batch (first ``max_curves`` vehicles)."""
    t = res.t
    n = res.pos.shape[1]
    curves = [Curve(t, res.ref[:, 0], "x reference", color="#000000", dashed=True)]
    for i in range(min(n, max_curves)):
        curves.append(Curve(t, res.pos[:, i, 0], color="#0072B2", width=1.0))
    tilt = [Curve(t, np.degrees(res.tilt[:, i]), color="#D55E00", width=1.0)
            for i in range(min(n, max_curves))]
    return save_figure(path, [Panel(curves, ylabel="x [m]"), Panel(tilt, ylabel="tilt [deg]")],
                       title=f"Monte Carlo: {n} vehicles, mass/inertia/thrust +-20 %")
