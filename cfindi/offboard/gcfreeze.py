"""Keep the garbage collector's full passes short while a control loop flies.

CPython's cyclic collector scans every tracked object in a generation-2 pass while holding the
GIL: in the ground-station process after connecting (cflib, numba, numpy, the TOCs) one pass
took up to 40 ms here (measured with ``gc.callbacks`` during `cfindi bench offboard`), i.e. four
lost 100 Hz periods for every thread. :func:`gc.freeze` moves the objects that exist at take-off
into a permanent generation that the collector no longer scans; objects created during the
flight are still collected. Reference counted, so several controllers in one process can fly;
a long-lived process (the GUI) may hold one reference for its whole life.
"""
from __future__ import annotations

import gc
import threading

_lock = threading.Lock()
_users = 0


def acquire() -> None:
    """Freeze the current heap — call when a control loop starts. Every call freezes what
    exists now. No collection first: ``gc.freeze`` only moves lists (O(1)), while a full pass
    over a long-running process' heap took hundreds of ms and, mid-flight, tripped the 0.3 s
    stale-telemetry failsafe (garbage frozen now is collected after the last release)."""
    global _users
    with _lock:
        _users += 1
        gc.freeze()


def release() -> None:
    """Undo :func:`acquire` (last user unfreezes); extra calls are ignored."""
    global _users
    with _lock:
        if _users == 0:
            return
        _users -= 1
        if _users == 0:
            gc.unfreeze()


def users() -> int:
    """Control loops currently holding the freeze."""
    return _users
