"""Parameter values with firmware semantics: defaults, change callbacks, persistent store.

The persistent store models the firmware's EEPROM key/value store (fw ``param_logic.c``
paramPersistentStore/Clear/GetState): a stored value survives a reboot of the instance and is
applied at boot. With ``path`` set, the store is a JSON file (``{"group.name": value}``) so it
also survives a process restart; otherwise it lives as long as the :class:`ParamStore`.
"""
from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from cfindi.errors import ConfigError, ParamError
from cfindi.mock.toc import ParamEntry, ParamToc, coerce


class ParamStore:
    """Current values of a :class:`ParamToc` and its persistent store."""

    def __init__(self, toc: ParamToc, path: str | os.PathLike | None = None) -> None:
        self.toc = toc
        self.path = Path(path) if path else None
        self.stored: dict[str, float | int] = {}
        if self.path and self.path.exists():
            try:
                raw = json.loads(self.path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise ConfigError(f"persistent param store {self.path}: {exc}") from exc
            if not isinstance(raw, dict):
                raise ConfigError(f"persistent param store {self.path}: not a JSON object")
            self.stored = {k: v for k, v in raw.items() if isinstance(v, (int, float))}

    def apply_stored(self) -> None:
        """Boot: set every persistent param that has a stored value (unknown names ignored)."""
        for name, value in self.stored.items():
            e = self.toc.by_name.get(name)
            if e is not None and e.persistent:
                self.set(e, value)

    def on_change(self, name: str, fn: Callable[[ParamEntry], None]) -> None:
        """Call ``fn(entry)`` after every change of ``name`` (link write or local set)."""
        self.toc.by_name[name].on_change.append(fn)

    def get(self, name: str) -> float | int:
        return self.toc.by_name[name].value

    def set(self, entry: ParamEntry | str, value: float | int) -> float | int:
        """Store ``value`` converted to the param's C type and run its callbacks.

        Raises ParamError for an unknown name. NaN is accepted for floats as the firmware does
        (consumers validate); integer params reject NaN/inf.
        """
        e = self.toc.by_name.get(entry) if isinstance(entry, str) else entry
        if e is None:
            raise ParamError(f"unknown parameter {entry!r}")
        if isinstance(value, float) and not math.isfinite(value) and e.ctype not in (
                "float", "double", "FP16"):
            raise ParamError(f"{e.full_name}: {value} for an integer parameter")
        e.value = coerce(e.ctype, value)
        for fn in list(e.on_change):
            fn(e)
        return e.value

    # -- persistent store (fw misc commands 3/4/5) ---------------------------------------
    def store(self, e: ParamEntry) -> bool:
        """Persist the current value; False if the param is not persistent."""
        if not e.persistent:
            return False
        self.stored[e.full_name] = e.value
        return self._save()

    def clear(self, e: ParamEntry) -> bool:
        """Remove the stored value (the current value is kept, as in the firmware)."""
        if not e.persistent:
            return False
        self.stored.pop(e.full_name, None)
        return self._save()

    def stored_value(self, e: ParamEntry) -> float | int | None:
        v = self.stored.get(e.full_name)
        return None if v is None else coerce(e.ctype, v)

    def _save(self) -> bool:
        if self.path is None:
            return True
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=".params.")
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                json.dump(self.stored, fh, indent=1, sort_keys=True)
            os.replace(tmp, self.path)
            return True
        except OSError:
            return False
