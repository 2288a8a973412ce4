"""Parameter store by firmware name for the firmware-form controllers in simulations.

Values are held as the firmware holds them (:func:`cfindi.fw.toc.c_value`: float params
rounded to float32, integer params as ints of their C type). Unlike the mock's store
(:mod:`cfindi.mock.params`, which stores what the firmware would store, NaN included, and feeds the
same controllers through ``cfindi.mock.ctrl_adapters.LiveParams``), bad writes here (unknown name,
NaN/inf, out of range, non-number) raise :class:`cfindi.errors.ParamError` and leave the store
unchanged: a simulation must not run on a value no one could have meant.
"""
from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from cfindi.errors import ParamError
from cfindi.fw.names import ALL_PARAMS, PID_PARAMS, FwParam
from cfindi.fw.toc import FLOAT_TYPES, c_value, int_range

def _stored(spec: FwParam, value: float | int) -> float | int:
    return c_value(spec.ctype, value)


class FwParams:
    """Mutable name -> value store over a fixed list of :class:`FwParam` (defaults at creation).

    ``vector(names)`` gives the float64 kernel vector in the requested order (cached; the cache
    is invalidated by ``set``). ``version`` increments on every successful write.
    """

    def __init__(self, specs: Iterable[FwParam] = ALL_PARAMS + PID_PARAMS) -> None:
        self._spec: dict[str, FwParam] = {}
        for s in specs:
            self._spec.setdefault(s.name, s)
        self._val: dict[str, float | int] = {n: _stored(s, s.default) for n, s in self._spec.items()}
        self._cache: dict[tuple[str, ...], np.ndarray] = {}
        self.version = 0

    def names(self) -> list[str]:
        """All parameter names (firmware spelling)."""
        return list(self._spec)

    def spec(self, name: str) -> FwParam:
        """The :class:`FwParam` of ``name``; ParamError if unknown."""
        try:
            return self._spec[name]
        except KeyError:
            raise ParamError(f"unknown parameter {name!r}") from None

    def __contains__(self, name: object) -> bool:
        return name in self._spec

    def get(self, name: str) -> float | int:
        """Current value (float32-rounded for float params)."""
        self.spec(name)
        return self._val[name]

    def set(self, name: str, value: float | int | str) -> float | int:
        """Write ``value`` with the firmware's type; returns the stored value."""
        s = self.spec(name)
        if isinstance(value, str):
            try:
                value = float(value)
            except ValueError:
                raise ParamError(f"{name}: {value!r} is not a number") from None
        if isinstance(value, bool):
            value = int(value)
        if not isinstance(value, (int, float, np.integer, np.floating)):
            raise ParamError(f"{name}: {value!r} is not a number")
        if not math.isfinite(float(value)):
            raise ParamError(f"{name}: refusing non-finite value {value!r}")
        if s.ctype not in FLOAT_TYPES:
            lo, hi = int_range(s.ctype)
            if float(value) != int(value) or not lo <= int(value) <= hi:
                raise ParamError(f"{name}: {value!r} is not a valid {s.ctype}")
        stored = c_value(s.ctype, value)
        if s.readonly:
            raise ParamError(f"{name} is read-only")
        self._val[name] = stored
        self._cache.clear()
        self.version += 1
        return stored

    def update(self, values: dict[str, float | int]) -> None:
        """Set several parameters (all validated before any is written)."""
        backup, version = dict(self._val), self.version
        try:
            for k, v in values.items():
                self.set(k, v)
        except ParamError:
            self._val, self.version = backup, version
            self._cache.clear()
            raise

    def reset_defaults(self) -> None:
        """Reboot: every parameter back to its default (nothing is persistent for INDI)."""
        self._val = {n: _stored(s, s.default) for n, s in self._spec.items()}
        self._cache.clear()
        self.version += 1

    def vector(self, names: tuple[str, ...]) -> np.ndarray:
        """float64 vector of ``names`` in order (read-only view, cached until the next write)."""
        v = self._cache.get(names)
        if v is None:
            v = np.array([float(self.get(n)) for n in names], dtype=np.float64)
            v.setflags(write=False)
            self._cache[names] = v
        return v

    def as_dict(self) -> dict[str, float | int]:
        """Snapshot of all values."""
        return dict(self._val)
