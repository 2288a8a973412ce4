"""What the identification panel draws, as ``cfindi.plotting`` panels (pure Python, no Qt).

The curves are the fit data the ``cfindi.ident`` result objects carry; the layout follows the
thesis figures (and ``cfindi.ident.plots``, which writes the same figures as PNG):
effectiveness fit + residual per axis, Fig 3-5 (G1 vs G2 contribution on yaw), Fig 3-7
(normalised actuator steps with the eq 3.11 fit), Fig 3-8 (thrust mapping).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from cfindi.plotting import Curve, Panel

MAX_POINTS = 4000  #: per curve, for an interactive redraw

Figure = tuple[str, list[Panel]]


def _thin(*arrays: np.ndarray) -> list[np.ndarray]:
    n = len(arrays[0])
    step = max(1, n // MAX_POINTS)
    return [np.asarray(a)[::step] for a in arrays]


def effectiveness_figures(res: Any) -> list[Figure]:
    """One fit/residual figure per axis, then Fig 3-5 (yaw contributions)."""
    names = {"p": "roll", "q": "pitch", "r": "yaw"}
    figs: list[Figure] = []
    for a in res.axes:
        t, y, f, r = _thin(a.t, a.target, a.fit.fitted, a.fit.residual)
        fit_name = "fit G1·u̇_fa" + (" + G2·ü_fa" if a.axis == "r" else "")
        figs.append((f"{names[a.axis]}: G1 = {a.g1:.4g} ± {a.g1_ci95:.2g}, R² = {a.r2:.3f}", [
            Panel([Curve(t, y, "measured ω̈_f"), Curve(t, f, fit_name, dashed=True)],
                  ylabel="[rad/s³]", title=f"{names[a.axis]}: eq 3.10 fit"),
            Panel([Curve(t, r, "residual")], ylabel="[rad/s³]", hlines=(0.0,), title="residual")]))
    yaw = res.axis("r")
    t, y, c1, c2 = _thin(yaw.t, yaw.target, yaw.fit.theta[0] * yaw.regressors[:, 0],
                         yaw.fit.theta[1] * yaw.regressors[:, 1])
    figs.append(("Fig 3-5: G1 and G2 contributions (yaw)", [
        Panel([Curve(t, y, "ω̈_f,z measured", color="#888888"), Curve(t, c1, "G1·u̇_fa"),
               Curve(t, c2, "G2·ü_fa")], ylabel="[rad/s³]",
              title="Contribution of G1 and G2 to the yaw axis")]))
    return figs


def actuator_figure(res: Any) -> Figure:
    """Fig 3-7: every detected step, normalised, with the fitted first-order response."""
    curves = []
    for k, s in enumerate(res.steps):
        y0 = float(s.y[s.t < 0].mean()) if np.any(s.t < 0) else float(s.y[0])
        scale = s.dy if s.dy != 0 else 1.0
        curves.append(Curve(s.t, (s.y - y0) / scale, f"step {k + 1}" if k < 6 else "", width=1.0))
    tt = np.linspace(0.0, max(float(res.steps[0].t[-1]), 1e-3), 300) if res.steps else np.zeros(1)
    curves.append(Curve(tt, 1.0 - np.exp(-tt / res.tau_fit), f"fit T = {res.tau_fit * 1e3:.1f} ms",
                        color="#000000", width=3.0))
    return (f"Fig 3-7: T = {res.tau_fit * 1e3:.1f} ms (fit), {res.tau_63 * 1e3:.1f} ms (63.2 %)", [
        Panel(curves, ylabel="normalised response [-]", xlabel="time after step [s]",
              hlines=(0.632, 1.0), title=f"{res.response} after steps of {res.command}")])


def thrust_map_figure(res: Any) -> Figure:
    """Fig 3-8: eq 3.17 fit of the derivatives and the mapped command vs the specific force."""
    t, y, f, acc, cmd = _thin(res.t, res.fit.fitted + res.fit.residual, res.fit.fitted,
                              res.acc_f, res.cmd_fa)
    mapped = res.k_cmd * cmd
    offset = float(np.mean(acc - mapped))
    return (f"Fig 3-8: K_cmd = {res.k_cmd:.4g} ± {res.k_cmd_ci95:.2g}, R² = {res.r2:.3f}", [
        Panel([Curve(t, y, "d/dt H·f (measured)"), Curve(t, f, "K_cmd · d/dt H·A'·T_cmd", dashed=True)],
              ylabel="[m/s³]", title="eq 3.17 fit"),
        Panel([Curve(t, acc, "H·f measured"), Curve(t, mapped + offset, "K_cmd·H·A'·T_cmd", dashed=True)],
              ylabel="[m/s²]", title="mapped command vs specific force")])
