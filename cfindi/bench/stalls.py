"""Machine-stall probe shared by the timing benchmarks.

On a shared VM the whole guest can stop for tens of milliseconds (hypervisor steal time): an idle
Python process sleeping 1 ms saw 19 gaps over 15 ms in 10 s here. A benchmark that measures a
loop's timing therefore runs this probe — a separate process doing nothing but a 5 ms sleep loop —
and reports its figure both raw and with the periods that overlap a probe stall removed.
Times are CLOCK_MONOTONIC (``time.monotonic``), common to every process of the machine.
"""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

_PROBE = (
    "import json,sys,time\n"
    "end=time.monotonic()+float(sys.argv[1]); b=[]\n"
    "while time.monotonic()<end:\n"
    "    time.sleep(0.005); b.append(time.monotonic())\n"
    "g=[(b[i],b[i+1]) for i in range(len(b)-1) if b[i+1]-b[i]>float(sys.argv[2])]\n"
    "print(json.dumps({'stalls':g,'n':len(b)}))\n"
)


def start_probe(seconds: float, min_gap_s: float = 0.03) -> subprocess.Popen:
    """Start the probe for ``seconds``; it reports its sleep-loop gaps longer than ``min_gap_s``."""
    return subprocess.Popen([sys.executable, "-c", _PROBE, str(seconds), str(min_gap_s)],
                            stdout=subprocess.PIPE, text=True)


def read_stalls(probe: subprocess.Popen, timeout: float = 10.0) -> list[tuple[float, float]]:
    """Wait for the probe and return its stall intervals ``[(t0, t1), ...]`` (monotonic s)."""
    try:
        out, _ = probe.communicate(timeout=timeout)
        return [(float(a), float(b)) for a, b in json.loads(out)["stalls"]]
    except (subprocess.TimeoutExpired, ValueError, KeyError, TypeError):
        probe.kill()
        return []


def overlaps(t0: np.ndarray, t1: np.ndarray, stalls: list[tuple[float, float]]) -> np.ndarray:
    """Boolean mask: interval ``[t0[i], t1[i]]`` overlaps any stall interval."""
    t0, t1 = np.asarray(t0, dtype=float), np.asarray(t1, dtype=float)
    mask = np.zeros(t0.shape, dtype=bool)
    for s0, s1 in stalls:
        mask |= (t0 < s1) & (s0 < t1)
    return mask
