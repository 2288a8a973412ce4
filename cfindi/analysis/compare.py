"""INDI against the cascaded PID baseline under the same disturbances (simulated).

Both controllers are the firmware forms (cfindi.fw.indi.FirmwareINDI, cfindi.fw.pid_controller.
FirmwarePID with the CF2 default gains) flying the same plant, sensors and noise seed, holding a
position in position mode; the disturbance starts at ``t_dist`` (default 4 s, after the
start-up transients of both controllers have died out). Cases:

* ``mass``: ``mass_kg`` attached at the CG at ``t_dist`` and kept (the thesis' 5 g experiment);
  deviation = altitude error (NED z − z_ref) [m];
* ``gust``: a "1-cos" wind gust of ``gust_mps`` along world north lasting ``gust_s``;
  deviation = north position error [m].

Figures: peak |deviation| after ``t_dist``, recovery time = time after ``t_dist`` until
|deviation| stays below max(10 % of the peak, ``floor_m``) for the rest of the run (NaN if it
does not within the run), and the RMS deviation after ``t_dist``.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from cfindi.analysis.loops import recovery_time
from cfindi.params.vehicle import VehicleParams

HOVER = (0.0, 0.0, -1.0)


def make(kind: str, vehicle: VehicleParams):
    """Controller by name: ``indi`` (firmware INDI), ``pid`` (firmware PID), ``thesis-indi``."""
    if kind == "indi":
        from cfindi.fw.indi import FirmwareINDI

        return FirmwareINDI()
    if kind == "pid":
        from cfindi.fw.pid_controller import FirmwarePID

        return FirmwarePID()
    if kind == "thesis-indi":
        from cfindi.sim.scenarios import make_controller

        return make_controller("thesis", vehicle)
    from cfindi.errors import ConfigError

    raise ConfigError(f"unknown controller {kind!r} (indi | pid | thesis-indi)")


def deviation_metrics(t: np.ndarray, dev: np.ndarray, t_dist: float,
                      floor_m: float = 0.01) -> dict[str, float]:
    """Peak, recovery time and RMS of a deviation signal after ``t_dist``."""
    after = t >= t_dist
    base = float(np.mean(dev[(t >= t_dist - 0.5) & (t < t_dist)])) if np.any(t < t_dist) else 0.0
    d = dev - base
    peak = float(np.max(np.abs(d[after])))
    band = max(0.1 * peak, floor_m)
    return {"peak_m": peak, "recovery_s": recovery_time(t, d, t_dist, band),
            "rms_m": float(np.sqrt(np.mean(d[after] ** 2))), "band_m": band}


def run_case(kind: str, case: str, vehicle: VehicleParams, *, mass_kg: float = 0.005,
             gust_mps: float = 3.0, gust_s: float = 1.0, t_dist: float = 4.0,
             duration: float = 12.0, seed: int = 0, sensors: Any = None):
    """Simulate one controller in one case; returns the SimResult."""
    from cfindi.dynamics.disturbances import Disturbance, Gust, Step
    from cfindi.dynamics.sensors import SensorConfig
    from cfindi.dynamics.state import hover_state
    from cfindi.sim.simulate import hold_reference, simulate

    if case == "mass":
        dist = Disturbance(mass=(Step(t_dist, float("inf"), mass_kg),))
    elif case == "gust":
        dist = Disturbance(gusts=(Gust(t_dist, gust_s, (gust_mps, 0.0, 0.0)),))
    else:
        from cfindi.errors import ConfigError

        raise ConfigError(f"unknown case {case!r} (mass | gust)")
    sensors = SensorConfig.crazyflie() if sensors is None else sensors
    if kind != "thesis-indi" and hasattr(sensors, "rotor_measured"):
        sensors = dataclasses.replace(sensors, rotor_measured=False)
    return simulate(make(kind, vehicle), vehicle, duration=duration,
                    reference=hold_reference(HOVER), x0=hover_state(vehicle, HOVER),
                    disturbance=dist, sensors=sensors, seed=seed)


def compare_pid(vehicle: VehicleParams, *, controllers: tuple[str, ...] = ("indi", "pid"),
                cases: tuple[str, ...] = ("mass", "gust"), mass_kg: float = 0.005,
                gust_mps: float = 3.0, gust_s: float = 1.0, t_dist: float = 4.0,
                duration: float = 12.0, seed: int = 0, out_dir: str | Path | None = None
                ) -> dict[str, Any]:
    """Run every controller in every case; figures per case and controller (+ PNG overlays and
    flight logs in ``out_dir`` if given)."""
    report: dict[str, Any] = {"vehicle": vehicle.name, "mass_kg": mass_kg, "gust_mps": gust_mps,
                              "gust_s": gust_s, "t_dist_s": t_dist, "duration_s": duration,
                              "seed": seed, "cases": {}}
    for case in cases:
        rows, curves = {}, {}
        for kind in controllers:
            res = run_case(kind, case, vehicle, mass_kg=mass_kg, gust_mps=gust_mps, gust_s=gust_s,
                           t_dist=t_dist, duration=duration, seed=seed)
            axis = 2 if case == "mass" else 0
            dev = res.pos[:, axis] - HOVER[axis]
            m = deviation_metrics(res.t, dev, t_dist)
            m["status"] = res.overall_status.name
            rows[kind] = m
            curves[kind] = (res.t, dev)
            if out_dir is not None:
                from cfindi.sim.export import write_flight_log

                write_flight_log(res, vehicle, Path(out_dir) / f"{case}_{kind}.csv", case)
        report["cases"][case] = rows
        if out_dir is not None:
            from cfindi.plotting import Curve, Panel, save_figure

            what = "altitude error z − z_ref (NED, + down)" if case == "mass" else \
                "north position error"
            save_figure(Path(out_dir) / f"compare_{case}.png", [Panel(
                [Curve(t, d, f"{k}: peak {rows[k]['peak_m'] * 100:.1f} cm, recovery "
                             f"{rows[k]['recovery_s']:.2f} s") for k, (t, d) in curves.items()],
                ylabel=f"{what} [m]", title=f"{case}: INDI vs PID (same plant, noise, seed)")])
    return report
