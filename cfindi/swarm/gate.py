"""Rendezvous of the vehicles of one swarm step ("start together", "all reach before next").

A vehicle that left the swarm (failsafe, link loss, finished) is no longer waited for; a gate
wait returns early when its ``abort`` predicate becomes true (cancel, own failsafe).
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable, Hashable, Iterable


class StepGate:
    """``wait(key, name, participants)`` blocks until every participant still in the swarm
    has arrived at ``key``."""

    def __init__(self) -> None:
        self._cv = threading.Condition()
        self._arrived: dict[Hashable, set[str]] = {}
        self._left: set[str] = set()

    def leave(self, name: str) -> None:
        """``name`` takes no further part: nobody waits for it any more."""
        with self._cv:
            self._left.add(name)
            self._cv.notify_all()

    def wake(self) -> None:
        """Re-check every waiter's abort predicate now."""
        with self._cv:
            self._cv.notify_all()

    def wait(self, key: Hashable, name: str, participants: Iterable[str],
             abort: Callable[[], bool], timeout: float | None = None) -> bool:
        """Arrive at ``key``; True when all (remaining) participants arrived, False on abort or
        after ``timeout`` [s]."""
        want = set(participants)
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._cv:
            self._arrived.setdefault(key, set()).add(name)
            while True:
                if abort():
                    return False
                if want <= (self._arrived[key] | self._left):
                    return True
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    return False
                self._cv.wait(0.05 if left is None else min(left, 0.05))  # abort is polled
