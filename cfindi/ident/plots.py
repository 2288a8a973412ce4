"""PNG figures of the estimators (fit, residuals, Fig 3-5 contributions, Fig 3-7, Fig 3-8)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from cfindi.ident.actuator import ActuatorResult
from cfindi.ident.effectiveness import AXIS_NAMES, AXES, EffectivenessResult
from cfindi.ident.thrust_map import ThrustMapResult
from cfindi.plotting import Curve, Panel, save_figure

_MAX_POINTS = 6000


def _thin(*arrays: np.ndarray) -> list[np.ndarray]:
    n = len(arrays[0])
    step = max(1, n // _MAX_POINTS)
    return [np.asarray(a)[::step] for a in arrays]


def plot_effectiveness(res: EffectivenessResult, out_dir: str | Path) -> list[Path]:
    """Per-axis fit + residual figure and the yaw contribution plot (Fig 3-5)."""
    out_dir = Path(out_dir)
    paths = []
    for a in res.axes:
        name = AXIS_NAMES[AXES.index(a.axis)]
        t, y, f, r = _thin(a.t, a.target, a.fit.fitted, a.fit.residual)
        panels = [Panel([Curve(t, y, "measured ω̈_f"), Curve(t, f, "fit G1·u̇_fa" +
                                                          (" + coupling" if a.coupling else "") +
                                                          (" + G2·ü_fa" if a.axis == "r" else ""),
                                                          dashed=True)],
                        ylabel="[rad/s³]", title=f"{name}: eq 3.10 fit, R² = {a.r2:.3f}"),
                  Panel([Curve(t, r, "residual")], ylabel="[rad/s³]", hlines=(0.0,),
                        title="residual")]
        paths.append(save_figure(out_dir / f"effectiveness_{name}.png", panels,
                                 title=f"G1_{a.axis} = {a.g1:.4g} ± {a.g1_ci95:.2g} per unit"))
    yaw = res.axis("r")
    t, y, c1, c2 = _thin(yaw.t, yaw.target, yaw.fit.theta[0] * yaw.regressors[:, 0],
                         yaw.fit.theta[1] * yaw.regressors[:, 1])
    paths.append(save_figure(out_dir / "effectiveness_contributions_yaw.png", [
        Panel([Curve(t, y, "ω̈_f,z measured", color="#888888"), Curve(t, c1, "G1·u̇_fa"),
               Curve(t, c2, "G2·ü_fa")], ylabel="[rad/s³]",
              title="Contribution of G1 and G2 to the yaw axis (Fig 3-5)")]))
    return paths


def plot_actuator(res: ActuatorResult, out_dir: str | Path) -> list[Path]:
    """Every detected step, normalised, with its eq 3.11 fit (Fig 3-7)."""
    curves = []
    for k, s in enumerate(res.steps):
        y0 = float(s.y[s.t < 0].mean()) if np.any(s.t < 0) else float(s.y[0])
        scale = s.dy if s.dy != 0 else 1.0
        curves.append(Curve(s.t, (s.y - y0) / scale, f"step {k + 1}" if k < 6 else "",
                            width=1.0))
    tt = np.linspace(0.0, max(float(res.steps[0].t[-1]), 1e-3), 300)
    curves.append(Curve(tt, 1.0 - np.exp(-tt / res.tau_fit), f"fit T = {res.tau_fit * 1e3:.1f} ms",
                        color="#000000", width=3.0))
    return [save_figure(Path(out_dir) / "actuator_steps.png", [
        Panel(curves, ylabel="normalised response [-]", xlabel="time after step [s]",
              hlines=(0.632, 1.0),
              title=f"{res.response} after steps of {res.command} (Fig 3-7); 63.2 % rule: "
                    f"{res.tau_63 * 1e3:.1f} ms")])]


def plot_thrust_map(res: ThrustMapResult, out_dir: str | Path) -> list[Path]:
    """Fig 3-8: derivatives (fit) and the mapped command against the measured acceleration."""
    t, y, f, acc, cmd = _thin(res.t, res.fit.fitted + res.fit.residual, res.fit.fitted,
                              res.acc_f, res.cmd_fa)
    mapped = res.k_cmd * cmd
    offset = float(np.mean(acc - mapped))
    return [save_figure(Path(out_dir) / "thrust_map.png", [
        Panel([Curve(t, y, "d/dt H·f (measured)"), Curve(t, f, "K_cmd · d/dt H·A'·T_cmd",
                                                         dashed=True)],
              ylabel="[m/s³]", title=f"eq 3.17 fit: K_cmd = {res.k_cmd:.4g} (R² = {res.r2:.3f})"),
        Panel([Curve(t, acc, "H·f measured"), Curve(t, mapped + offset, "K_cmd·H·A'·T_cmd",
                                                    dashed=True)],
              ylabel="[m/s²]", title="mapped command vs specific force (Fig 3-8)")])]
