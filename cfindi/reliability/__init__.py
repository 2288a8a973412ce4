"""Reliability campaign (docs/reliability.md): fuzzing, link faults, bad input, data safety and soak runs.

* :mod:`cfindi.reliability.mockhost` — a mock Crazyflie in its own process, controlled and
  observed through a JSON-lines pipe (never through the radio link under test).
* :mod:`cfindi.reliability.fuzz` — seeded CRTP fuzzing of a mock over real UDP.
* :mod:`cfindi.reliability.faults` — missions under injected link faults, measured.
* :mod:`cfindi.reliability.soak` — a long mission with memory/thread/sample accounting.
* ``python -m cfindi.reliability {fuzz,faults,soak,kill}`` — the documented long runs.
"""
from __future__ import annotations
