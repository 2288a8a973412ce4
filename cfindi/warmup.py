"""Compile (or load from numba's on-disk cache) every numba kernel of the project once.

The first call of a numba kernel in a process compiles it (seconds, holding the GIL) or loads it
from the cache (~0.3-1 s). Doing that inside a timed operation — a cflib handshake against an
in-process mock, a link watchdog — starves the other threads. ``python -m cfindi.warmup`` (run
by ``dev.py test`` before the suite) fills the cache so every later process only loads it.
"""
from __future__ import annotations

import time


def warm_up() -> dict[str, float]:
    """Run each kernel family once on a tiny problem; returns seconds spent per family."""
    spent: dict[str, float] = {}

    def timed(name: str, fn) -> None:
        t0 = time.perf_counter()
        fn()
        spent[name] = round(time.perf_counter() - t0, 3)

    from cfindi.params import load_vehicle
    from cfindi.sim.scenarios import run_scenario

    timed("sim_thesis", lambda: run_scenario("hover", load_vehicle("thesis"), "thesis", duration=0.05))
    timed("sim_firmware", lambda: run_scenario("hover", load_vehicle("cf21"), "firmware",
                                                duration=0.05))
    timed("sim_batch", lambda: run_scenario("montecarlo", load_vehicle("thesis"), "thesis",
                                             duration=0.05, n=3))
    timed("sim_fused", lambda: __import__("cfindi.sim.montecarlo", fromlist=["x"]).warm_up())

    def mock_vehicle() -> None:
        from mock import MockCrazyflie

        for controller in (1, 3):  # PID and INDI onboard controllers
            with MockCrazyflie(port=0, speed="stepped", controller=controller) as m:
                m.advance(0.02)

    timed("mock", mock_vehicle)

    def offboard_loop() -> None:
        import numpy as np

        from cfindi.control.base import pack_reference
        from cfindi.control.gains import load_gains
        from cfindi.control.indi_outer import ThesisOuterLoop

        vehicle = load_vehicle("cf21")
        outer = ThesisOuterLoop(load_gains("firmware_like").with_(outer_rate_hz=100.0),
                                vehicle.mass, vehicle.max_thrust(), vehicle.motor_tau)
        outer.step_inplace(outer.init(), np.zeros(12), pack_reference(batch_shape=()), np.zeros(8))

    timed("offboard", offboard_loop)
    return spent


if __name__ == "__main__":
    t = time.perf_counter()
    parts = warm_up()
    print(f"[warmup] numba kernels ready in {time.perf_counter() - t:.1f} s {parts}", flush=True)
