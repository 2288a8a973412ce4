"""Compile (or load from numba's on-disk cache) the project's numba kernels before timed work.

The first call of a numba kernel in a process compiles it (~40 s for all of them on a cold
cache, holding the GIL) or loads it from the cache (~0.3-1 s). Doing that inside a timed
operation — a cflib handshake, the 100 Hz offboard loop, a link watchdog — starves the other
threads. Every command that flies or serves a link calls :func:`ensure_kernels` first
(``FOR_COMMAND`` names the kernel families each needs); ``python -m cfindi.warmup`` (run by
``dev.py test`` before the suite) fills the cache for every family.
"""
from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

#: kernel families each command needs before its first timed operation (the mock itself,
#: in-process or as a child process, warms its own kernels before it serves the link; a parent
#: that spawns a mock process warms "mock" first so the child only loads the cache).
FOR_COMMAND: dict[str, tuple[str, ...]] = {
    "demo": ("mock", "offboard"),
    "fly": ("offboard",),
    "gui": ("mock", "offboard", "sim_firmware"),  # sim_firmware: the Tune panel's predictions
    "mock": ("mock",),
    "tune": ("mock", "offboard", "sim_firmware"),
    "bench": ("sim_thesis", "sim_firmware", "sim_batch", "sim_fused", "mock", "offboard"),
}


def _sim_thesis() -> None:
    from cfindi.params import load_vehicle
    from cfindi.sim.scenarios import run_scenario

    run_scenario("hover", load_vehicle("thesis"), "thesis", duration=0.05)


def _sim_firmware() -> None:
    from cfindi.params import load_vehicle
    from cfindi.sim.scenarios import run_scenario

    run_scenario("hover", load_vehicle("cf21"), "firmware", duration=0.05)


def _sim_batch() -> None:
    from cfindi.params import load_vehicle
    from cfindi.sim.scenarios import run_scenario

    run_scenario("montecarlo", load_vehicle("thesis"), "thesis", duration=0.05, n=3)


def _sim_fused() -> None:
    from cfindi.sim.montecarlo import warm_up as warm_fused

    warm_fused()  # the fused single/parallel loops of simulate(engine="fused")


def _mock() -> None:
    from cfindi.mock import MockCrazyflie

    for controller in (1, 3):  # PID and INDI onboard controllers (the core warms both too)
        with MockCrazyflie(port=0, speed="stepped", controller=controller) as m:
            m.advance(0.02)


def _offboard() -> None:
    import numpy as np

    from cfindi.control.base import pack_reference
    from cfindi.control.gains import load_gains
    from cfindi.control.indi_outer import ThesisOuterLoop
    from cfindi.params import load_vehicle

    vehicle = load_vehicle("cf21")
    outer = ThesisOuterLoop(load_gains("firmware_like").with_(outer_rate_hz=100.0),
                            vehicle.mass, vehicle.max_thrust(), vehicle.motor_tau)
    outer.step_inplace(outer.init(), np.zeros(12), pack_reference(batch_shape=()), np.zeros(8))


FAMILIES: dict[str, Callable[[], None]] = {
    "sim_thesis": _sim_thesis, "sim_firmware": _sim_firmware, "sim_batch": _sim_batch,
    "sim_fused": _sim_fused, "mock": _mock, "offboard": _offboard,
}


def warm_up(families: tuple[str, ...] | None = None) -> dict[str, float]:
    """Run each kernel family (all by default) once on a tiny problem; seconds per family."""
    spent: dict[str, float] = {}
    for name in families or tuple(FAMILIES):
        t0 = time.perf_counter()
        FAMILIES[name]()
        spent[name] = round(time.perf_counter() - t0, 3)
    return spent


def _dispatchers() -> list:
    """Every numba dispatcher defined at module level in the loaded cfindi/mock modules."""
    try:
        from numba.core.registry import CPUDispatcher
    except ImportError:  # pragma: no cover - numba is a hard dependency
        return []
    out = []
    for name, mod in list(sys.modules.items()):
        if mod is None or not name.startswith(("cfindi", "mock")):
            continue
        out += [v for v in list(vars(mod).values()) if isinstance(v, CPUDispatcher)]
    return out


def compiled_count(dispatchers: list | None = None) -> int:
    """Signatures numba compiled (cache misses) so far in this process for ``dispatchers``."""
    total = 0
    for d in _dispatchers() if dispatchers is None else dispatchers:
        total += sum(d.stats.cache_misses.values())
    return total


def ensure_kernels(command: str, *, out: TextIO | None = None) -> dict:
    """Load or compile the kernels ``command`` needs (:data:`FOR_COMMAND`) before any timed
    operation. On a cold cache (something had to be compiled) prints one line saying so, with
    the time it took, to ``out`` (stderr by default). Returns ``{"families": {name: s},
    "compiled": n, "seconds": s, "cold": bool}``."""
    from cfindi.errors import ConfigError

    if command not in FOR_COMMAND:
        raise ConfigError(f"no kernel list for command {command!r}; known: {sorted(FOR_COMMAND)}")
    stream = sys.stderr if out is None else out
    t0 = time.perf_counter()
    before = compiled_count()
    families = warm_up(FOR_COMMAND[command])
    n = compiled_count() - before
    seconds = time.perf_counter() - t0
    if n:
        print(f"[cfindi] cold numba cache: compiled {n} kernel signature(s) in {seconds:.1f} s "
              f"before {command} starts (later runs load them from the cache)",
              file=stream, flush=True)
    return {"families": families, "compiled": n, "seconds": round(seconds, 3), "cold": n > 0}


if __name__ == "__main__":
    t = time.perf_counter()
    parts = warm_up()
    print(f"[warmup] numba kernels ready in {time.perf_counter() - t:.1f} s {parts}", flush=True)
