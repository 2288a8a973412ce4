"""How far a thread got, and where it is: the lockstep clock's settle watchdog tells a busy
participant (still making progress) from a stuck one, and names where a stuck one is."""
from __future__ import annotations

import threading
import time


def position(thread: threading.Thread) -> float | tuple | None:
    """How far ``thread`` got: its CPU time [s] where the OS tells (Linux, macOS), else its
    innermost Python frame and instruction (coarser: a tight loop releases the GIL always at
    the same instruction); None: unknown."""
    try:
        return time.clock_gettime(time.pthread_getcpuclockid(thread.ident))
    except (AttributeError, OSError, TypeError):
        pass
    import sys

    frame = sys._current_frames().get(thread.ident)  # noqa: SLF001
    return None if frame is None else (id(frame), frame.f_code, frame.f_lasti)


def where(thread: threading.Thread) -> str:
    """Innermost frames of ``thread`` (for the settle-timeout warning)."""
    import sys
    import traceback

    frame = sys._current_frames().get(thread.ident)  # noqa: SLF001 - diagnostics only
    if frame is None:
        return ""
    return "\n" + "".join(traceback.format_stack(frame, limit=4))
