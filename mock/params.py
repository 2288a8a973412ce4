"""The firmware's persistent parameter store (EEPROM) next to the mock's one parameter store.

The values themselves live in :class:`cfindi.fw.params.ParamStore` (``Policy.FIRMWARE``, built by
:class:`cfindi.mock.core.Core`). :class:`Eeprom` models the firmware's EEPROM key/value store
(fw ``param_logic.c`` paramPersistentStore/Clear/GetState): a stored value survives a reboot of
the instance and is applied at boot. With ``path`` set, it is a JSON file
(``{"group.name": value}``) so it also survives a process restart; otherwise it lives as long as
the :class:`Eeprom`.
"""
from __future__ import annotations

import json
import logging
import os
import tempfile
from pathlib import Path

from cfindi.errors import ConfigError
from cfindi.fw.params import ParamEntry, ParamStore
from cfindi.fw.toc import c_value

_log = logging.getLogger(__name__)


class Eeprom:
    """Persistent values of a :class:`ParamStore`'s persistent params (by full name)."""

    def __init__(self, params: ParamStore, path: str | os.PathLike | None = None) -> None:
        self.params = params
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
            e = self.params.by_name.get(name)
            if e is not None and e.persistent:
                self.params.set(e, value)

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
        return None if v is None else c_value(e.ctype, v)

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
        except OSError as exc:  # the firmware answers a failed EEPROM write with an error code
            _log.warning("persistent param store %s not written: %s", self.path, exc)
            return False
