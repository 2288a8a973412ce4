"""Thread-safe, non-blocking signals (the typed twin of cflib's ``Caller``).

Link callbacks arrive on cflib's receive thread, on the setpoint-streamer thread and on the
link monitor thread. A :class:`Signal` can be connected/disconnected from any thread while it is
being emitted; a subscriber that raises is logged and does not stop the others. Subscribers must
return quickly (copy the data, set an event, post to a queue): the emitting thread is a link
thread and a slow subscriber delays every other packet.
"""
from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any, Generic, TypeVar

T = TypeVar("T")
_log = logging.getLogger(__name__)


class Signal(Generic[T]):
    """A list of callbacks ``cb(*args)``; ``emit`` calls each one on the emitting thread."""

    def __init__(self, name: str = "") -> None:
        self.name = name
        self._lock = threading.Lock()
        self._subs: tuple[Callable[..., Any], ...] = ()

    def connect(self, callback: Callable[..., Any], *, first: bool = False) -> Callable[..., Any]:
        """Add ``callback`` (idempotent); returns it so it can be used as a decorator.

        ``first=True`` puts it before the subscribers connected so far (a control loop that
        must act on a sample before recorders and displays see it)."""
        with self._lock:
            if callback not in self._subs:
                self._subs = (callback, *self._subs) if first else (*self._subs, callback)
        return callback

    def disconnect(self, callback: Callable[..., Any]) -> None:
        """Remove ``callback`` if connected (no error otherwise)."""
        with self._lock:
            self._subs = tuple(c for c in self._subs if c != callback)

    def emit(self, *args: Any) -> None:
        """Call every subscriber with ``args``; exceptions are logged, never propagated."""
        for cb in self._subs:  # tuple snapshot: safe against concurrent (dis)connects
            try:
                cb(*args)
            except Exception:  # noqa: BLE001 - a broken subscriber must not kill a link thread
                _log.exception("subscriber %r of signal %s raised", cb, self.name)

    def __len__(self) -> int:
        return len(self._subs)
