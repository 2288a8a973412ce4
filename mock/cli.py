"""Command line of the mock: `python -m cfindi.mock`, the `cfindi-mock` script and `cfindi mock` (which
registers these options) run N simulated Crazyflies on udp://HOST:PORT..PORT+N-1 until
interrupted."""
from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
import time

from cfindi.errors import ConfigError


def add_mock_arguments(p: argparse.ArgumentParser) -> None:
    """Options shared by `cfindi mock` and `python -m cfindi.mock`."""
    p.add_argument("--port", type=int, default=19850, help="first UDP port (default 19850)")
    p.add_argument("--count", type=int, default=1, help="number of instances (consecutive ports)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default loopback; another address only when asked)")
    p.add_argument("--vehicle", default="cf21", help="vehicle: a name in vehicles.toml (cf21, heavy, weak_motor, ...) or FILE.toml")
    p.add_argument("--speed", default="realtime",
                   help="realtime | max | a factor such as 2 (sim time vs wall time)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (instance i uses seed+i)")
    p.add_argument("--controller", type=int, default=0, choices=(0, 1, 3),
                   help="boot value of stabilizer.controller "
                        "(0 auto as the firmware, 1 PID, 3 INDI)")
    p.add_argument("--spacing", type=float, default=0.5, help="start positions along x [m]")
    p.add_argument("--start", action="append", metavar="X,Y,Z",
                   help="start position of the next instance, firmware world ENU [m] "
                        "(repeat once per instance; overrides --spacing)")
    p.add_argument("--group-size", type=int, default=0, metavar="G",
                   help="run the instances in processes of G vehicles each, one shared world "
                        "(0: all in this process; ~10 %% of a core per vehicle, docs/swarm.md)")
    p.add_argument("--radio-budget", type=float, metavar="PPS",
                   help="the instances are Crazyflies on ONE Crazyradio doing PPS exchanges/s in "
                        "total (radio link model, shared; docs/swarm.md); one process only")
    p.add_argument("--world-shm", help=argparse.SUPPRESS)  # a group of --group-size: the world
    p.add_argument("--world-size", type=int, default=0, help=argparse.SUPPRESS)
    p.add_argument("--world-first", type=int, default=0, help=argparse.SUPPRESS)
    p.add_argument("--mission", metavar="FILE",
                   help="swarm mission file: its [[vehicles]] give --count and the start "
                        "positions (docs/swarm.md)")
    p.add_argument("--noise", type=float, default=1.0,
                   help="sensor/estimate noise scale (0 = ideal)")
    p.add_argument("--persist", help="JSON file of the persistent-parameter store "
                                     "(instance i: FILE.i when --count > 1)")
    p.add_argument("--no-flow-deck", action="store_true",
                   help="no Flow deck v2 fitted (deck.bcFlow2 = 0; default: fitted)")
    p.add_argument("--require-arming", action="store_true",
                   help="motors need an arming command (CONFIG_MOTORS_REQUIRE_ARMING=y)")
    p.add_argument("--duration", type=float, default=0.0, help="stop after this many seconds")
    p.add_argument("--usdlog", help="record the flight as a firmware-format micro-SD log "
                   "(500 Hz brushed CF2.1 + RPM deck preset; config.txt next to it; instance i: FILE.i when --count > 1)")
    p.add_argument("--usd-dir", help="fit a micro-SD deck whose card is this folder (deck.bcUSD = 1; "
                   "usd.logging 1 starts a new file logNN there, 0 closes it; what `cfindi tune --usd DIR` reads)")
    g = p.add_argument_group(
        "link faults (changeable at run time through sim.* params)",
        "With the radio model (default when a loss is given) --loss-in/--loss-out are "
        "packet error rates per radio attempt of the uplink packet and of its ack: retried as "
        "the Crazyradio does (mock/radio.py), they cost latency and rarely a packet. "
        "--link-model raw drops single UDP datagrams instead (a stress test: cflib never resends "
        "over UDP). Without any fault option the link is ideal.")
    g.add_argument("--link-model", choices=("auto", "radio", "raw"), default="auto",
                   help="auto (default): radio if a loss is given, else raw (delays only)")
    g.add_argument("--loss-in", type=float, default=0.0,
                   help="radio: PER of the uplink packet per attempt; raw: P(drop a datagram "
                        "from the client)")
    g.add_argument("--loss-out", type=float, default=0.0,
                   help="radio: PER of the ack (downlink) per attempt; raw: P(drop a datagram "
                        "to the client)")
    g.add_argument("--latency-ms", type=float, default=0.0,
                   help="added delay of every packet (radio: both ways; raw: outgoing)")
    g.add_argument("--jitter-ms", type=float, default=0.0, help="extra uniform 0..J ms delay")
    g.add_argument("--dup-in", type=float, default=0.0,
                   help="raw only: P(process a received datagram twice)")
    g.add_argument("--dup-out", type=float, default=0.0, help="raw only: P(send a datagram twice)")


def link_model(args: argparse.Namespace) -> str:
    """The FaultConfig link model for the options: "auto" -> radio when a loss is given (the
    default meaning of --loss-*), else raw (a pure delay, or an ideal link when all are 0)."""
    mode = getattr(args, "link_model", "auto")
    if mode != "auto":
        return mode
    lossy = any(getattr(args, n, 0.0) for n in ("loss_in", "loss_out"))
    return "radio" if lossy else "raw"


def _starts(args: argparse.Namespace) -> list[tuple[float, float, float]] | None:
    """Explicit start positions (ENU) from --mission or --start; sets args.count to match."""
    if getattr(args, "mission", None):
        from cfindi import frames
        from cfindi.swarm.spec import load_swarm_mission

        sm = load_swarm_mission(args.mission)
        args.count = len(sm.vehicles)
        return [tuple(float(c) for c in frames.ned_to_enu(v.start_ned)) for v in sm.vehicles]
    if not getattr(args, "start", None):
        return None
    out = []
    for text in args.start:
        try:
            xyz = tuple(float(c) for c in text.split(","))
        except ValueError:
            xyz = ()
        if len(xyz) != 3 or not all(map(math.isfinite, xyz)):
            raise ConfigError(f"--start {text!r}: give X,Y,Z in metres")
        out.append(xyz)
    if args.count not in (1, len(out)):
        raise ConfigError(f"--count {args.count} but {len(out)} --start position(s)")
    args.count = len(out)
    return out


def run_mock(args: argparse.Namespace) -> int:
    """Start the instances, print their URIs, serve until SIGINT/SIGTERM or --duration."""
    from cfindi.mock.faults import FaultConfig
    from cfindi.mock.instance import start_many

    starts = _starts(args)
    if args.count < 1 or args.count > 64:
        raise ConfigError(f"--count {args.count}: use 1..64")
    if args.speed == "stepped":
        raise ConfigError("--speed stepped is for in-process tests (MockCrazyflie.advance)")
    faults = FaultConfig(args.loss_in, args.loss_out, args.latency_ms, args.jitter_ms,
                         args.dup_in, args.dup_out, link=link_model(args)).validate()
    budget = getattr(args, "radio_budget", None)
    if budget is not None and not (math.isfinite(budget) and budget > 0):
        raise ConfigError(f"--radio-budget {budget:g}: packets per second must be > 0")
    if budget is not None and 0 < args.group_size < args.count:
        raise ConfigError("--radio-budget: the vehicles of one radio run in one process "
                          "(leave out --group-size)")
    from cfindi.warmup import ensure_kernels

    ensure_kernels("mock")  # before the first instance serves its link
    if 0 < args.group_size < args.count:
        from cfindi import frames
        from cfindi.mock.cli_groups import run_groups

        ned = [(i * args.spacing, 0.0, 0.0) for i in range(args.count)]
        return run_groups(args, starts or [tuple(float(c) for c in frames.ned_to_enu(p))
                                           for p in ned])
    world = None
    if args.world_shm:
        from cfindi.mock.world import World

        world = World(args.world_size, shm_name=args.world_shm, create=False)
    mocks = []
    try:
        mocks = start_many(
            args.count, args.port, args.host, args.spacing, persist=args.persist, starts=starts,
            speed=args.speed, faults=faults, vehicle=args.vehicle, seed=args.seed,
            controller=args.controller, noise=args.noise, require_arming=args.require_arming,
            flow_deck=not args.no_flow_deck, usdlog=args.usdlog, world=world,
            usd_dir=args.usd_dir, world_first=args.world_first,
            radio_budget=budget)
        for m in mocks:
            print(m.uri, flush=True)
        stop = threading.Event()
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                signal.signal(sig, lambda *_: stop.set())
            except ValueError:  # not the main thread
                pass
        t_end = time.monotonic() + args.duration if args.duration > 0 else None
        while not stop.is_set():
            stop.wait(0.2 if t_end is None else max(0.0, min(0.2, t_end - time.monotonic())))
            if t_end is not None and time.monotonic() >= t_end:
                break
        if len(mocks) > 1 and mocks[0].world is not None:
            rec = mocks[0].world.min_separation
            print(f"shared world: true minimum separation {rec.distance:.3f} m between instances "
                  f"{rec.pair[0]} and {rec.pair[1]} at t = {rec.t:.2f} s", file=sys.stderr)
        if budget is not None:
            ex = sum(m.server.faults.radio.stats["exchanges"] for m in mocks)
            print(f"shared radio: {ex} exchanges of {budget:g}/s budget", file=sys.stderr)
        for m in mocks:
            srv = m.server
            print(f"{m.uri}: rx {srv.rx_count} tx {srv.tx_count} datagrams, "
                  f"{srv.tx_dropped} tx dropped by the OS, {srv.error_count} handler error(s)",
                  file=sys.stderr)
            if m.errors:
                print(f"{m.uri}: {m.server.error_count} handler error(s); first:\n{m.errors[0]}",
                      file=sys.stderr)
    finally:
        for m in mocks:
            m.stop()
        if world is not None:
            world.close()
    return 0
