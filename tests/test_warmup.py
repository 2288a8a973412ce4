"""The warm-up touches every kernel family and reports the time each took; afterwards the work
of a flight (the mock's physics and INDI, the offboard outer loop) compiles nothing more."""
from __future__ import annotations

import math
import sys

import numpy as np

from cfindi.warmup import warm_up


def _compiled() -> dict[str, int]:
    """Compiled signatures of every numba dispatcher at module level of cfindi / mock."""
    from numba.core.dispatcher import Dispatcher

    out = {}
    for name, mod in list(sys.modules.items()):
        if mod is None or not name.startswith(("cfindi", "mock")):
            continue
        for attr, obj in list(vars(mod).items()):
            if isinstance(obj, Dispatcher):
                out[f"{name}.{attr}"] = len(obj.signatures)
    return out


def test_warm_up_runs_every_kernel_family_and_a_flight_compiles_nothing_more():
    spent = warm_up()
    assert set(spent) == {"sim_thesis", "sim_firmware", "sim_batch", "mock", "offboard"}
    assert all(v > 0.0 and math.isfinite(v) for v in spent.values()), spent
    before = _compiled()
    assert sum(before.values()) > 10  # the kernels were found (and compiled or loaded)
    from cfindi.control.base import pack_reference
    from cfindi.offboard.control_loop import build_outer_loop
    from mock import MockCrazyflie

    for controller in (1, 3):
        with MockCrazyflie(port=0, speed="stepped", controller=controller) as m:
            m.advance(0.1)
    setup = build_outer_loop("firmware_like")
    out = np.zeros(8)
    setup.outer.step_inplace(setup.outer.init(), np.zeros(12), pack_reference(batch_shape=()), out)
    assert np.all(np.isfinite(out))
    after = _compiled()
    new = {k: (before.get(k, 0), n) for k, n in after.items() if n != before.get(k, 0)}
    assert not new, f"compiled after the warm-up (inside a flight): {new}"
