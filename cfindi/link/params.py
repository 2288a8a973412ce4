"""Parameters: typed get / set with read-back verification, persistent store (on cflib ``Param``).

Every write is checked against the vehicle's TOC before anything is sent (name exists, writable,
value finite and representable in the TOC type), then written with cflib's ``set_value`` (which
waits for the firmware's echo), then read back with a fresh read request and compared (floats at
float32/FP16 precision). Nothing here retries silently: a missing echo or a wrong read-back raises
:class:`cfindi.errors.ParamError` / :class:`cfindi.errors.LinkTimeout`.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING

from cfindi.errors import LinkTimeout, ParamError
from cfindi.fw.params import checked_value
from cfindi.fw.params import same_value as fw_same_value
from cfindi.fw.toc import FLOAT_TYPES

if TYPE_CHECKING:
    from cfindi.link.owner import CfOwner


@dataclass(frozen=True)
class ParamInfo:
    """A TOC entry: ``ctype`` is cflib's type name (``"float"``, ``"uint8_t"``, ...)."""

    name: str
    ctype: str
    readonly: bool
    persistent: bool

    @property
    def is_float(self) -> bool:
        return self.ctype in FLOAT_TYPES


def coerce(info: ParamInfo, value: object) -> int | float:
    """Check ``value`` against the TOC type; returns the value as it will be stored
    (:func:`cfindi.fw.params.checked_value`, the validated policy of the parameter store).

    Raises:
        ParamError: NaN/inf, a non-integral value for an integer type, or out of range.
    """
    return checked_value(info.name, info.ctype, value)


def same_value(info: ParamInfo, a: float, b: float) -> bool:
    """Equality at the TOC type's precision."""
    return fw_same_value(info.ctype, a, b)


def _parse(info: ParamInfo, text: str) -> int | float:
    return float(text) if info.is_float else int(text)


class ParamClient:
    """Typed parameter access for one vehicle (``vehicle.params``)."""

    def __init__(self, vehicle: CfOwner) -> None:
        self._vehicle = vehicle

    def toc(self) -> dict[str, ParamInfo]:
        """Parameter TOC of the connected vehicle."""
        cf = self._vehicle.require_cf()
        out: dict[str, ParamInfo] = {}
        for g, els in cf.param.toc.toc.items():
            for n, el in els.items():
                full = f"{g}.{n}"
                out[full] = ParamInfo(full, el.ctype, el.access == 1, bool(el.is_persistent()))
        return out

    def info(self, name: str) -> ParamInfo:
        """TOC entry of ``name``; raises ParamError if the vehicle has no such parameter."""
        cf = self._vehicle.require_cf()
        el = cf.param.toc.get_element_by_complete_name(name) if "." in name else None
        if el is None:
            raise ParamError(f"parameter {name!r} is not in the vehicle's TOC")
        return ParamInfo(name, el.ctype, el.access == 1, bool(el.is_persistent()))

    def cached(self, name: str) -> int | float:
        """Last value cflib received for ``name`` (no traffic)."""
        info = self.info(name)
        g, n = name.split(".", 1)
        try:
            return _parse(info, self._vehicle.require_cf().param.values[g][n])
        except KeyError as exc:
            raise ParamError(f"no value received yet for {name}") from exc

    def _await_update(self, name: str, send, timeout: float) -> str:
        cf = self._vehicle.require_cf()
        g, n = name.split(".", 1)
        got: list[str] = []
        ev = threading.Event()

        def cb(_name: str, value: str) -> None:
            got.append(value)
            ev.set()

        cf.param.add_update_callback(group=g, name=n, cb=cb)
        try:
            send()
            if not ev.wait(timeout):
                raise LinkTimeout(f"no answer for parameter {name} within {timeout:.1f} s")
        finally:
            cf.param.remove_update_callback(group=g, name=n, cb=cb)
        return got[-1]

    def get(self, name: str, *, timeout: float = 2.0) -> int | float:
        """Fresh read of ``name`` from the vehicle (one read request round trip)."""
        info = self.info(name)
        cf = self._vehicle.require_cf()
        text = self._await_update(name, lambda: cf.param.request_param_update(name), timeout)
        return _parse(info, text)

    def set(self, name: str, value: object, *, verify: bool = True, timeout: float = 2.0) -> int | float:
        """Write ``value`` and (by default) read it back; returns the read-back value.

        Raises:
            ParamError: unknown/read-only name, value not representable, or read-back mismatch.
            LinkTimeout: no echo or no read-back within ``timeout`` [s].
        """
        info = self.info(name)
        if info.readonly:
            raise ParamError(f"parameter {name} is read-only")
        stored = coerce(info, value)
        cf = self._vehicle.require_cf()
        self._await_update(name, lambda: cf.param.set_value(name, stored), timeout)
        if not verify:
            return stored
        back = self.get(name, timeout=timeout)
        if not same_value(info, back, stored):
            raise ParamError(f"{name}: wrote {stored!r} but read back {back!r}")
        return back

    def persist(self, name: str, *, timeout: float = 2.0) -> None:
        """Store the current value of a persistent parameter in the vehicle's EEPROM.

        Raises:
            ParamError: the parameter is not persistent on this firmware, or the store failed.
        """
        info = self.info(name)
        if not info.persistent:
            raise ParamError(f"parameter {name} is not persistent on this firmware (nothing stored)")
        cf = self._vehicle.require_cf()
        ok: list[bool] = []
        ev = threading.Event()

        def cb(_name: str, success: bool) -> None:
            ok.append(bool(success))
            ev.set()

        cf.param.persistent_store(name, cb)
        if not ev.wait(timeout):
            raise LinkTimeout(f"no answer to the persistent store of {name} within {timeout:.1f} s")
        if not ok[-1]:
            raise ParamError(f"the vehicle refused to store {name}")
