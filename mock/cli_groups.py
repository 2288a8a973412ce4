"""`cfindi mock --count N --group-size G`: the N mocks in ceil(N/G) processes, one shared world.

A mock vehicle's 1 kHz loop costs ~10 % of a core (measured, docs/swarm.md): eight in one
interpreter saturate its GIL and fall behind real time. Groups run as ``python -m cfindi.mock``
children joined by a shared-memory :class:`cfindi.mock.world.World`; this process creates the world,
relays the children's URI lines (in vehicle order) and stops them on SIGINT/SIGTERM/--duration.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading
import time

from cfindi.errors import ConfigError

_PASS = ("host", "vehicle", "speed", "controller", "noise", "link_model", "loss_in", "loss_out",
         "latency_ms", "jitter_ms", "dup_in", "dup_out")


def child_args(args: argparse.Namespace, first: int, count: int,
               starts: list[tuple[float, float, float]], shm: str) -> list[str]:
    """``python -m cfindi.mock`` arguments of the group of vehicles ``first .. first+count-1``."""
    out = [sys.executable, "-m", "cfindi.mock", "--count", str(count),
           "--port", str(args.port + first if args.port else 0), "--seed", str(args.seed + first),
           "--world-shm", shm, "--world-size", str(args.count), "--world-first", str(first)]
    for name in _PASS:
        out += ["--" + name.replace("_", "-"), str(getattr(args, name))]
    for flag in ("no_flow_deck", "require_arming"):
        if getattr(args, flag):
            out.append("--" + flag.replace("_", "-"))
    for s in starts[first:first + count]:
        out.append("--start=" + ",".join(repr(float(c)) for c in s))  # "=": leading minus
    return out


def run_groups(args: argparse.Namespace, starts: list[tuple[float, float, float]]) -> int:
    """Start the groups, print every URI, serve until interrupted or --duration."""
    from cfindi.mock.world import World

    if args.persist or getattr(args, "usdlog", None):
        raise ConfigError("--persist/--usdlog with --group-size: not supported (files per "
                          "process)")
    g = args.group_size
    world = World(args.count, shm_name=f"cfindi_mock_{os.getpid()}")
    procs: list[subprocess.Popen] = []
    try:
        for first in range(0, args.count, g):
            n = min(g, args.count - first)
            procs.append(subprocess.Popen(child_args(args, first, n, starts, world._shm.name),
                                          stdout=subprocess.PIPE, text=True))
        for p in procs:  # URIs in vehicle order: group by group
            for _ in range(min(g, args.count - g * procs.index(p))):
                line = p.stdout.readline().strip()
                if not line.startswith("udp://"):
                    raise ConfigError(f"a mock group failed to start: {line!r}")
                print(line, flush=True)
        stop = threading.Event()
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                signal.signal(sig, lambda *_: stop.set())
            except ValueError:
                pass
        t_end = time.monotonic() + args.duration if args.duration > 0 else None
        while not stop.is_set() and all(p.poll() is None for p in procs):
            stop.wait(0.2)
            if t_end is not None and time.monotonic() >= t_end:
                break
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
        world.close()
    return 0
