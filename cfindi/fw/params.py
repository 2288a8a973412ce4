"""The one store of firmware parameters: TOC order, C types, defaults with their source, read-back.

:class:`ParamStore` holds entries in TOC order (the order they were added), each typed by the
firmware's C type (cflib's type names), with its boot default, the document that default comes
from, the param.h flags (read-only, persistent, core) and its current value as the firmware holds
it (:func:`cfindi.fw.toc.c_value`: float32-rounded floats, integers of their C type). Users:
the mock Crazyflie (its whole param TOC), the firmware-form controllers of the simulator
(:class:`FwParams`: the INDI + PID catalogue) and, through :func:`checked_value`, the ground
station's writes to a real vehicle (:mod:`cfindi.link.params`, :mod:`cfindi.params.indi_set`).

The one behavioural difference is the store's :class:`Policy`:

* ``Policy.FIRMWARE`` (the mock): a write stores what the firmware stores. ``param_logic.c``
  copies the bytes of a write into the variable, so a float param takes NaN or ±inf as written
  and the consumers (the controllers) see it; an integer param gets the value wrapped to its C
  type; NaN/inf for an integer param (possible only from local code) raises ParamError.
  Read-only params are writable locally (the firmware's own code sets deck flags); the param
  service refuses link writes to them as the firmware does.
* ``Policy.VALIDATED`` (simulations, the ground station): :func:`checked_value` refuses a
  non-number, NaN/inf, a value outside the C type or not integral for an integer type, and
  read-only params; a refused write raises ParamError and leaves the store unchanged (a
  simulation must not run on a value no one could have meant).

Both policies raise ParamError for an unknown name.
"""
from __future__ import annotations

import enum
import math
import struct
from collections.abc import Callable, Iterable
from typing import Protocol

import numpy as np

from cfindi.errors import ConfigError, ParamError
from cfindi.fw.names import ALL_PARAMS, PID_PARAMS
from cfindi.fw.toc import (
    FLOAT_TYPES, PARAM_CORE, PARAM_EXTENDED, PARAM_RO, PARAM_TYPE_CODES, STRUCT_FMT, c_value,
    int_range,
)


class Policy(enum.Enum):
    """What a write may store (see the module docstring)."""

    FIRMWARE = "firmware"  #: as the firmware: NaN/inf in a float param, local writes to read-only
    VALIDATED = "validated"  #: refuse anything no one could have meant


class ParamDef(Protocol):
    """What a parameter definition provides (:class:`cfindi.fw.names.ParamSpec`)."""

    name: str
    ctype: str
    default: float | int
    readonly: bool
    persistent: bool
    core: bool


def checked_value(name: str, ctype: str, value: object) -> float | int:
    """``value`` as a ``ctype`` param will store it, or ParamError (Policy.VALIDATED).

    Raises:
        ParamError: a non-number, NaN/inf, a float that overflows ``ctype``, a non-integral value
            for an integer type, or an integer outside the type's range.
    """
    if isinstance(value, bool):
        value = int(value)
    if not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParamError(f"{name}: value {value!r} is not a number")
    v = float(value)
    if not math.isfinite(v):
        raise ParamError(f"{name}: value {value!r} is not finite")
    if ctype in FLOAT_TYPES:
        stored = float(c_value(ctype, v))
        if not math.isfinite(stored):
            raise ParamError(f"{name}: {value!r} overflows {ctype}")
        return stored
    if v != int(v):
        raise ParamError(f"{name} is {ctype}: {value!r} is not an integer")
    lo, hi = int_range(ctype)
    iv = int(value)
    if not lo <= iv <= hi:
        raise ParamError(f"{name} is {ctype}: {value!r} outside [{lo}, {hi}]")
    return iv


def firmware_value(name: str, ctype: str, value: float | int) -> float | int:
    """``value`` as the firmware stores it in ``ctype`` (Policy.FIRMWARE): floats as written
    (NaN/inf included), integers wrapped; ParamError for a non-number or NaN/inf in an integer
    param."""
    if isinstance(value, bool):
        value = int(value)
    if not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParamError(f"{name}: value {value!r} is not a number")
    if ctype not in FLOAT_TYPES and isinstance(value, (float, np.floating)) \
            and not math.isfinite(value):
        raise ParamError(f"{name}: {value} for an integer parameter")
    return c_value(ctype, value)


def same_value(ctype: str, a: float, b: float) -> bool:
    """Read-back equality at the C type's precision (a float param reads back float32/FP16)."""
    if ctype in FLOAT_TYPES:
        return (c_value(ctype, a) == c_value(ctype, b)
                or math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-12))
    return int(a) == int(b)


def split_name(name: str) -> tuple[str, str]:
    """(group, name) of a TOC name "group.name" (ConfigError if malformed or over the fw limit)."""
    group, sep, var = name.partition(".")
    if not sep or not group or not var:
        raise ConfigError(f"TOC name {name!r} is not 'group.name'")
    if len(group) + len(var) > 24:
        raise ConfigError(f"TOC name {name!r}: group+name > 24 characters (fw limit)")
    return group, var


class ParamEntry:
    """One parameter: TOC id, name, C type, default and its source, flags, current value.

    Assigning ``value`` is the firmware's own direct write of the variable (C conversion, no
    change callbacks, no client notification); writes by name go through
    :meth:`ParamStore.set`.
    """

    __slots__ = ("ident", "group", "name", "ctype", "default", "readonly", "persistent", "core",
                 "source", "on_change", "_value", "_store")

    def __init__(self, store: ParamStore, ident: int, group: str, name: str, ctype: str,
                 default: float | int, readonly: bool, persistent: bool, core: bool,
                 source: str) -> None:
        self._store = store
        self.ident, self.group, self.name, self.ctype = ident, group, name, ctype
        self.default = c_value(ctype, default)
        self.readonly, self.persistent, self.core, self.source = readonly, persistent, core, source
        self.on_change: list[Callable[[ParamEntry], None]] = []
        self._value = self.default

    @property
    def value(self) -> float | int:
        return self._value

    @value.setter
    def value(self, v: float | int) -> None:
        self._value = c_value(self.ctype, v)
        self._store._changed()

    @property
    def full_name(self) -> str:
        return f"{self.group}.{self.name}"

    @property
    def type_byte(self) -> int:
        """Param TOC type byte (fw ``param.h``): type code | extended | core | read-only."""
        t = PARAM_TYPE_CODES[self.ctype]
        if self.persistent:
            t |= PARAM_EXTENDED
        if self.core:
            t |= PARAM_CORE
        if self.readonly:
            t |= PARAM_RO
        return t

    @property
    def fmt(self) -> str:
        return STRUCT_FMT[self.ctype]

    def pack(self, value: float | int | None = None) -> bytes:
        """Value bytes as read back over the link, exactly sizeof(type)."""
        return struct.pack(self.fmt, self.value if value is None else value)

    def __repr__(self) -> str:
        return f"ParamEntry({self.full_name}: {self.ctype} = {self._value!r})"


class ParamStore:
    """Firmware parameters by name, in TOC order, with one write :class:`Policy`.

    ``vector(names)`` gives the float64 kernel vector in the requested order (read-only, cached
    until the next change); ``version`` increments on every change.
    """

    def __init__(self, specs: Iterable[ParamDef] = (), *,
                 policy: Policy = Policy.VALIDATED) -> None:
        self.policy = policy
        self.entries: list[ParamEntry] = []
        self.by_name: dict[str, ParamEntry] = {}
        self._cache: dict[tuple[str, ...], np.ndarray] = {}
        self._last: tuple[tuple[str, ...], np.ndarray] | None = None
        self.version = 0
        for s in specs:
            if s.name not in self.by_name:
                self.add_spec(s)

    def add(self, full_name: str, ctype: str, default: float | int, *, readonly: bool = False,
            persistent: bool = False, core: bool = False, source: str = "") -> ParamEntry:
        """Append a parameter whose value starts at ``default`` (ConfigError for a duplicate,
        a bad name or an unknown type)."""
        group, name = split_name(full_name)
        if ctype not in PARAM_TYPE_CODES:
            raise ConfigError(f"param type {ctype!r} of {full_name}")
        if full_name in self.by_name:
            raise ConfigError(f"duplicate parameter {full_name}")
        e = ParamEntry(self, len(self.entries), group, name, ctype, default, readonly,
                       persistent, core, source)
        self.entries.append(e)
        self.by_name[full_name] = e
        self._changed()
        return e

    def add_spec(self, s: ParamDef) -> ParamEntry:
        """Append a parameter definition (its ``source``, if it has one, is kept)."""
        return self.add(s.name, s.ctype, s.default, readonly=s.readonly,
                        persistent=s.persistent, core=s.core, source=getattr(s, "source", ""))

    def _changed(self) -> None:
        self._cache.clear()
        self._last = None
        self.version += 1

    def names(self) -> list[str]:
        """All parameter names (firmware spelling) in TOC order."""
        return list(self.by_name)

    def entry(self, name: str) -> ParamEntry:
        """The entry of ``name``; ParamError if unknown."""
        try:
            return self.by_name[name]
        except KeyError:
            raise ParamError(f"unknown parameter {name!r}") from None

    def __contains__(self, name: object) -> bool:
        return name in self.by_name

    def __len__(self) -> int:
        return len(self.entries)

    def get(self, name: str) -> float | int:
        """Current value (float32-rounded for float params)."""
        try:
            return self.by_name[name]._value  # inline: the mock reads params in its 1 kHz step
        except KeyError:
            raise ParamError(f"unknown parameter {name!r}") from None

    def set(self, name: ParamEntry | str, value: object) -> float | int:
        """Write ``value`` under the store's policy, run the change callbacks; returns the
        stored value."""
        e = name if isinstance(name, ParamEntry) else self.entry(name)
        if self.policy is Policy.VALIDATED:
            stored = checked_value(e.full_name, e.ctype, value)
            if e.readonly:
                raise ParamError(f"{e.full_name} is read-only")
        else:
            stored = firmware_value(e.full_name, e.ctype, value)  # type: ignore[arg-type]
        e.value = stored
        for fn in list(e.on_change):
            fn(e)
        return e.value

    def on_change(self, name: str, fn: Callable[[ParamEntry], None]) -> None:
        """Call ``fn(entry)`` after every :meth:`set` of ``name``."""
        self.entry(name).on_change.append(fn)

    def update(self, values: dict[str, float | int]) -> None:
        """Set several parameters; if one is refused, none keeps its new value (the callbacks
        of the writes before it have run)."""
        backup = {e.full_name: e.value for e in self.entries}
        version = self.version
        try:
            for k, v in values.items():
                self.set(k, v)
        except ParamError:
            for e in self.entries:
                e._value = backup[e.full_name]
            self._changed()
            self.version = version
            raise

    def reset_defaults(self) -> None:
        """Reboot: every parameter back to its default (no callbacks)."""
        for e in self.entries:
            e._value = e.default
        self._changed()

    def vector(self, names: tuple[str, ...]) -> np.ndarray:
        """float64 vector of ``names`` in order (read-only view, cached until the next change)."""
        last = self._last
        if last is not None and last[0] is names:  # a kernel's own order tuple: no hashing
            return last[1]
        v = self._cache.get(names)
        if v is None:
            v = np.array([float(self.get(n)) for n in names], dtype=np.float64)
            v.setflags(write=False)
            self._cache[names] = v
        self._last = (names, v)
        return v

    def as_dict(self) -> dict[str, float | int]:
        """Snapshot of all values."""
        return {e.full_name: e.value for e in self.entries}


class FwParams(ParamStore):
    """The validated store over the firmware-form controllers' catalogue (INDI + PID params of
    :mod:`cfindi.fw.names`), what a simulation's onboard controller reads."""

    def __init__(self, specs: Iterable[ParamDef] = ALL_PARAMS + PID_PARAMS) -> None:
        super().__init__(specs, policy=Policy.VALIDATED)
