"""Process-level accounting shared by the campaign: threads, sockets, memory."""
from __future__ import annotations

import os
import threading
import time


def thread_names() -> set[str]:
    """Names + idents of the live threads (ident keeps equally named threads apart)."""
    return {f"{t.name}#{t.ident}" for t in threading.enumerate()}


def socket_fds() -> set[str]:
    """Open socket file descriptors of this process (Linux /proc; empty set elsewhere)."""
    out = set()
    try:
        for fd in os.listdir("/proc/self/fd"):
            try:
                if os.readlink(f"/proc/self/fd/{fd}").startswith("socket:"):
                    out.add(fd)
            except OSError:
                pass
    except OSError:
        pass
    return out


def rss_kib() -> int:
    """Resident set size of this process [KiB] (Linux /proc; -1 elsewhere)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return -1


def wait_threads_gone(before: set[str], timeout: float = 5.0) -> list[str]:
    """Join every thread started since ``before`` (up to ``timeout`` [s] in total); returns the
    names of those still alive (a leak)."""
    deadline = time.monotonic() + timeout
    for t in threading.enumerate():
        if f"{t.name}#{t.ident}" not in before and t is not threading.current_thread():
            t.join(max(0.0, deadline - time.monotonic()))
    return sorted(n.split("#")[0] for n in thread_names() - before)
