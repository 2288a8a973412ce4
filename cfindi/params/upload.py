"""Upload / show / diff an INDI parameter set on a connected vehicle (``cfindi params ...``).

Order (firmware-indi.md 6.4): the ``ctrlINDI.*`` / ``posCtrlIndi.*`` values first, each written and
read back; then ``stabilizer.controller = 3`` LAST so ``controllerINDIInit`` re-creates the
filters with the new cut-offs. If INDI was already active (writing the active value does nothing)
and an init-only value changed, the controller is toggled 1 -> 3 — only on the ground: the upload
refuses to re-initialise a flying controller. The INDI parameters are volatile in the firmware;
``persist=True`` stores those the firmware marks persistent and reports the others.
"""
from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from cfindi.errors import LinkError, ParamError
from cfindi.fw import link_names as N
from cfindi.params.indi_set import INIT_ONLY, ParamSet, upload_order, validate

if TYPE_CHECKING:
    from cfindi.link.vehicle import Vehicle

TOGGLE_DWELL_S = 0.1  #: time on PID during the 1 -> 3 toggle [s] (the firmware loop runs at 1 kHz)


@dataclass
class UploadReport:
    written: list[tuple[str, float | int, float | int, float | int]] = field(default_factory=list)
    """(name, old value, requested, read back)"""
    reinitialised: bool = False
    persisted: list[str] = field(default_factory=list)
    not_persistent: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"written": [{"name": n, "old": o, "new": v, "read_back": r}
                            for n, o, v, r in self.written],
                "controller_reinitialised": self.reinitialised,
                "persisted": self.persisted, "not_persistent": self.not_persistent}


def _flying(vehicle: Vehicle) -> bool:
    """True when the supervisor says flying; an unknown state (no answer, no supervisor
    port) raises ParamError: an unknown state never counts as "on the ground"."""
    try:
        return bool(vehicle.supervisor_state()["is_flying"])
    except LinkError as exc:
        raise ParamError(f"refusing to (re)initialise the controller: cannot tell whether the "
                         f"vehicle is flying ({exc}); nothing written") from exc


def upload(vehicle: Vehicle, pset: ParamSet, *, persist: bool = False,
           progress: Callable[[str], None] | None = None) -> UploadReport:
    """Validate against the vehicle's TOC, then write + read back every value in order.

    Raises:
        ConfigError: the set is invalid or unsafe (nothing sent).
        ParamError: a read-back mismatch, or an init-only change while flying.
    """
    say = progress or (lambda s: None)
    values = validate(pset, vehicle.params.toc())
    current = {n: vehicle.params.cached(n) for n in values}
    ctrl_now = vehicle.params.cached(N.CONTROLLER)
    init_changed = any(n in values and values[n] != current.get(n) for n in INIT_ONLY)
    needs_toggle = ctrl_now == N.CONTROLLER_INDI and init_changed
    if (needs_toggle or ctrl_now != N.CONTROLLER_INDI) and _flying(vehicle):
        raise ParamError("refusing to (re)initialise the controller while flying; land first")
    rep = UploadReport()
    for name, value in upload_order(values):
        if name == N.CONTROLLER and needs_toggle:
            say(f"{N.CONTROLLER} = {N.CONTROLLER_PID} (toggle so the INDI init reads the new cut-offs)")
            vehicle.params.set(N.CONTROLLER, N.CONTROLLER_PID, verify=False)
            # let the stabilizer loop run its controller init on PID before switching back:
            # two writes inside one loop iteration would never re-initialise INDI
            threading.Event().wait(TOGGLE_DWELL_S)
            toggled = vehicle.params.get(N.CONTROLLER)
            rep.reinitialised = toggled == N.CONTROLLER_PID
            if not rep.reinitialised:
                say(f"warning: the vehicle reports {N.CONTROLLER} = {toggled} after the toggle "
                    "(no PID on board?): new filter cut-offs apply at its next controller init")
        back = vehicle.params.set(name, value)
        rep.written.append((name, current.get(name, ctrl_now), value, back))
        say(f"{name} = {back!r} (was {current.get(name, ctrl_now)!r})")
    rep.reinitialised = rep.reinitialised or ctrl_now != N.CONTROLLER_INDI
    if persist:
        for name, _ in upload_order(values):
            if vehicle.params.info(name).persistent:
                vehicle.params.persist(name)
                rep.persisted.append(name)
            else:
                rep.not_persistent.append(name)
        if rep.not_persistent:
            say(f"{len(rep.not_persistent)} parameter(s) are volatile in this firmware "
                "(re-upload after every reboot)")
    return rep


def show(vehicle: Vehicle, groups: tuple[str, ...] = N.INDI_GROUPS) -> dict[str, float | int]:
    """Fresh read of every parameter of ``groups`` plus ``stabilizer.controller``."""
    names = [n for n in vehicle.params.toc() if n.split(".")[0] in groups] + [N.CONTROLLER]
    return {n: vehicle.params.get(n) for n in names}


def diff(vehicle: Vehicle, pset: ParamSet) -> list[tuple[str, float | int | None, float | int, bool]]:
    """(name, vehicle value or None if absent, file value, differs) for every entry of the set."""
    from cfindi.link.params import same_value

    toc = vehicle.params.toc()
    rows = []
    for name, value in pset.values.items():
        info = toc.get(name)
        if info is None:
            rows.append((name, None, value, True))
            continue
        cur = vehicle.params.get(name)
        rows.append((name, cur, value, not same_value(info, cur, float(value))))
    return rows
