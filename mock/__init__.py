"""A simulated Crazyflie that speaks real CRTP over cflib's UDP link (udp://127.0.0.1:19850).

In-process use (tests, tools)::

    from mock import MockCrazyflie
    with MockCrazyflie(port=0, speed="stepped", seed=1) as cf:   # ephemeral port
        uri = cf.uri                      # "udp://127.0.0.1:NNNNN" for cflib
        cf.advance(2.0)                   # stepped clock: run 2 s of simulation
        cf.read(lambda v: v.x[0, 2])      # run a function on the loop thread (thread-safe)
"""
from __future__ import annotations

from mock.instance import MockCrazyflie, start_many

__all__ = ["MockCrazyflie", "start_many"]
