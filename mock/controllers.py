"""Adapters from the firmware setpoint/sensed state to the firmware-form
controllers (``cfindi.fw.indi`` = INDI, ``cfindi.fw.pid`` = PID, with ``cfindi.fw.power``).

``make_controller(value, vehicle) -> (adapter | None, kind)``: ``value`` is the requested
``stabilizer.controller``; 0 (auto) selects PID when available (as the firmware), else INDI.
An adapter has ``reset()``, ``step(setpoint, sensed) -> (pwm[4], motor_req[4])`` (called at
1 kHz), ``thrust`` (control.thrust, motor units) and ``output(name)`` (controller.* logs).
"""
from __future__ import annotations

import importlib

from cfindi.fw.toc import CONTROLLER_AUTO, CONTROLLER_INDI, CONTROLLER_PID


def _available(module: str, attr: str | None = None) -> bool:
    try:
        mod = importlib.import_module(module)
    except ImportError:
        return False
    return attr is None or hasattr(mod, attr)


def _pid_available() -> bool:
    """The firmware PID (attitude + rate + position loops) as one tick kernel, if written."""
    return _available("cfindi.fw.pid", "pid_tick_kernel")


def make_controller(value: int, vehicle):
    """Adapter for ``stabilizer.controller = value`` and the value the firmware reports."""
    if value == CONTROLLER_AUTO:
        value = CONTROLLER_PID if _pid_available() else CONTROLLER_INDI
    if value == CONTROLLER_PID and _pid_available():
        from mock.ctrl_adapters import PidAdapter
        return PidAdapter(vehicle, vehicle.pid_prm.vec), CONTROLLER_PID
    if value != CONTROLLER_INDI and _pid_available():  # unknown: the firmware's default (PID)
        from mock.ctrl_adapters import PidAdapter
        return PidAdapter(vehicle, vehicle.pid_prm.vec), CONTROLLER_PID
    from mock.ctrl_adapters import IndiAdapter
    return IndiAdapter(vehicle, vehicle.indi_prm.vec), CONTROLLER_INDI


def indi_params() -> list[tuple[str, str, float | int, bool]]:
    """(name, ctype, default, readonly, persistent) of the INDI and PID params (fw/names.py)."""
    try:
        from cfindi.fw import names
    except ImportError:
        return []
    return [(p.name, p.ctype, p.default, False, p.persistent)
            for p in names.INDI_PARAMS + getattr(names, "PID_PARAMS", ())]


def indi_log_vars(vehicle) -> list[tuple[str, str, object]]:
    """(name, ctype, getter) of every ctrlINDI.*/posCtrlIndi.* log variable (fw/names.py)."""
    try:
        from cfindi.fw import names
    except ImportError:
        return []
    return [(lv.name, lv.ctype, (lambda n: lambda: vehicle.controller.log_value(n)
                                 if vehicle.controller else 0.0)(lv.name))
            for lv in names.INDI_LOGS]
