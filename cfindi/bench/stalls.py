"""Machine-stall probes shared by the timing benchmarks.

On a shared VM the hypervisor can stop a virtual CPU for tens of milliseconds, and the guest does
not see it as steal time: a pure spin loop here lost 468 ms of 10 s in 51 gaps > 2 ms while the
kernel's run-queue delay of that process (``/proc/self/schedstat``) grew by only 1.9 ms — the
process was runnable and "running", the vCPU was not. A loop's timing measured on such a machine
contains these pauses, so a benchmark runs one probe process **pinned to each CPU** doing nothing
but a 1 ms sleep loop, and reports its figures both raw and with the periods that overlap a probe
gap removed. A probe counts only lateness the guest kernel cannot account for (its own run-queue
wait and run time are subtracted), so work of this machine competing for the CPU — the loop under
test included — is never mistaken for a machine stall.
Times are CLOCK_MONOTONIC (``time.monotonic``), common to every process of the machine.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass, field

import numpy as np

_PROBE = (
    "import json,os,signal,sys,time\n"
    "cpu=int(sys.argv[3]); stop=[]\n"
    "signal.signal(signal.SIGTERM,lambda *a: stop.append(1))\n"
    "if cpu>=0: os.sched_setaffinity(0,{cpu})\n"
    "try: os.sched_setscheduler(0,os.SCHED_FIFO,os.sched_param(99)); rt=True\n"
    "except (AttributeError,OSError): rt=False\n"
    "fd=os.open('/proc/thread-self/schedstat',os.O_RDONLY)\n"
    "rd=lambda: [int(x)/1e9 for x in os.pread(fd,128,0).split()[:2]]\n"
    "end=time.monotonic()+float(sys.argv[1]); lim=float(sys.argv[2]); g=[]; q=0.0\n"
    "last=time.monotonic(); e0,r0=rd()\n"
    "pp=os.getppid()\n"
    "while last<end and not stop and os.getppid()==pp:\n"
    "    time.sleep(0.001); t=time.monotonic(); e,r=rd(); late=t-last-0.001\n"
    "    if late>lim:\n"
    "        if rt or late-(r-r0)-(e-e0)>lim: g.append((last,t))\n"
    "        else: q+=late\n"
    "    last,e0,r0=t,e,r\n"
    "print(json.dumps({'stalls':g,'cpu':cpu,'queued_s':q,'rt':rt}))\n"
)


@dataclass
class StallReport:
    """What the probes saw: gap intervals ``[(t0, t1), ...]`` (monotonic s, all CPUs merged),
    the summed gap time [s], and the summed time of the probes' gaps the guest explains (the
    probe was waiting on the run queue behind other work of the same CPU) [s] — not stalls."""

    stalls: list[tuple[float, float]] = field(default_factory=list)
    by_cpu: dict[int, list[tuple[float, float]]] = field(default_factory=dict)
    gap_s: float = 0.0
    queued_s: float = 0.0
    probes: int = 0
    realtime: bool = True  #: every probe ran SCHED_FIFO 99 (never waits behind other work)

    def summary(self) -> dict:
        d = np.array([b - a for a, b in self.stalls]) * 1e3
        return {"probes": self.probes, "realtime_probes": self.realtime, "gaps": len(self.stalls),
                "gap_total_ms": round(self.gap_s * 1e3, 1),
                "gap_max_ms": round(float(d.max()), 1) if len(d) else 0.0,
                "gaps_explained_by_run_queue_ms": round(self.queued_s * 1e3, 1)}


def _cpus() -> list[int]:
    try:
        return sorted(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux: one unpinned probe
        return [-1]


def cpus() -> list[int]:
    """CPUs this process may run on (``[-1]`` where affinity is not supported)."""
    return _cpus()


def pin(pid: int, cpu: int | set[int]) -> bool:
    """Pin every thread of process ``pid`` (0: this one) to ``cpu`` (or a set of CPUs);
    threads started later inherit it. Returns False where affinity is not supported."""
    want = {cpu} if isinstance(cpu, int) else set(cpu)
    try:
        tids = [int(t) for t in os.listdir(f"/proc/{pid or 'self'}/task")]
        for tid in tids:
            os.sched_setaffinity(tid, want)
        return True
    except (AttributeError, OSError, ValueError):
        return False


def set_realtime(pid: int, priority: int | None = 20) -> bool:
    """Give every thread of process ``pid`` (0: this one) the real-time ``SCHED_FIFO`` policy at
    ``priority`` (None: back to ``SCHED_OTHER``); threads started later inherit it. Work of other
    processes then cannot delay it (a paused vCPU still can). False where not permitted."""
    try:
        if priority is None:
            policy, param = os.SCHED_OTHER, os.sched_param(0)
        else:
            policy, param = os.SCHED_FIFO, os.sched_param(int(priority))
        for tid in (int(t) for t in os.listdir(f"/proc/{pid or 'self'}/task")):
            os.sched_setscheduler(tid, policy, param)
        return True
    except (AttributeError, OSError, ValueError):
        return False


def start_probe(seconds: float, min_gap_s: float = 0.001,
                cpu_list: list[int] | None = None) -> list[subprocess.Popen]:
    """Start one probe per CPU (default: every CPU this process may use) for ``seconds``.

    Each sleeps 1 ms at a time and reports the gaps in which it woke late by more than
    ``min_gap_s`` [s] for reasons the guest kernel does not account for: the lateness minus the
    probe's own run-queue wait and run time (``/proc/thread-self/schedstat``) — a vCPU paused by
    the host, not other work of this machine competing for the CPU. Where permitted a probe runs
    ``SCHED_FIFO`` at priority 99 instead: it preempts everything at once (~10 us per ms of CPU),
    so nothing of this machine can delay it and every lateness counts (a host pause often
    starts at the very timer interrupt that woke the probe, i.e. inside its run-queue wait).
    A probe also ends when the process that started it exits (no orphan probes).
    """
    return [subprocess.Popen([sys.executable, "-c", _PROBE, str(seconds), str(min_gap_s), str(c)],
                             stdout=subprocess.PIPE, text=True) for c in (cpu_list or _cpus())]


def read_report(probes: list[subprocess.Popen], timeout: float = 10.0) -> StallReport:
    """Wait for the probes and merge what they saw (a probe that fails contributes nothing)."""
    rep = StallReport()
    for p in probes:
        try:
            out, _ = p.communicate(timeout=timeout)
            d = json.loads(out)
            gaps = [(float(a), float(b)) for a, b in d["stalls"]]
            rep.stalls += gaps
            rep.by_cpu[int(d["cpu"])] = sorted(gaps)
            rep.gap_s += sum(b - a for a, b in gaps)
            rep.queued_s += float(d["queued_s"])
            rep.probes += 1
            rep.realtime = rep.realtime and bool(d.get("rt"))
        except (subprocess.TimeoutExpired, ValueError, KeyError, TypeError):
            p.kill()
    rep.stalls.sort()
    return rep


def stop_probes(probes: list[subprocess.Popen], timeout: float = 10.0) -> StallReport:
    """End the probes now (SIGTERM: each stops its loop and reports what it saw so far) and
    merge their reports; for runs whose length is not known in advance."""
    for p in probes:
        if p.poll() is None:
            p.terminate()
    return read_report(probes, timeout=timeout)


def overlaps(t0: np.ndarray, t1: np.ndarray, stalls: list[tuple[float, float]]) -> np.ndarray:
    """Boolean mask: interval ``[t0[i], t1[i]]`` overlaps any stall interval."""
    t0, t1 = np.asarray(t0, dtype=float), np.asarray(t1, dtype=float)
    mask = np.zeros(t0.shape, dtype=bool)
    if not stalls:
        return mask
    s = np.asarray(stalls, dtype=float)
    # stalls sorted by start; an interval overlaps if some stall starts before t1 and ends after t0
    order = np.argsort(s[:, 0])
    s0, s1 = s[order, 0], np.maximum.accumulate(s[order, 1])
    k = np.searchsorted(s0, t1, side="left")  # stalls starting before t1: indices < k
    has = k > 0
    mask[has] = s1[k[has] - 1] > t0[has]
    return mask


def overlap_time(t0: float, t1: float, stalls: list[tuple[float, float]]) -> float:
    """Seconds of ``[t0, t1]`` covered by the union of the stall intervals."""
    cov, end = 0.0, t0
    for s0, s1 in sorted(stalls):
        a, b = max(s0, end), min(s1, t1)
        if b > a:
            cov += b - a
            end = b
    return cov
