"""A simulated Crazyflie that speaks real CRTP over cflib's UDP link (udp://127.0.0.1:19850).

In-process use (tests, tools)::

    from cfindi.mock import MockCrazyflie
    with MockCrazyflie(port=0, speed="stepped", seed=1) as cf:   # ephemeral port
        uri = cf.uri                      # "udp://127.0.0.1:NNNNN" for cflib
        cf.advance(2.0)                   # stepped clock: run 2 s of simulation
        cf.read(lambda v: v.x[0, 2])      # run a function on the loop thread (thread-safe)

This namespace is the mock's one seam: code outside mock/ (the CLI, benches, the GUI) imports
only the names below from ``mock``, never its submodules. They load on first use, so that
``import mock`` (e.g. by the CLI's argument parser) does not compile the simulator.
"""
from __future__ import annotations

import importlib
from typing import Any

#: public name -> the submodule defining it
_EXPORTS = {
    "MockCrazyflie": "cfindi.mock.instance",
    "start_many": "cfindi.mock.instance",
    "FaultConfig": "cfindi.mock.faults",
    "MockProcess": "cfindi.mock.process",
    "World": "cfindi.mock.world",
    "add_mock_arguments": "cfindi.mock.cli",
    "run_mock": "cfindi.mock.cli",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
