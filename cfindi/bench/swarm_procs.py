"""Child processes of `cfindi bench swarm`: the N mocks (one process, one shared world) and,
for the process-per-vehicle mode, one ground-station process per vehicle.

``python -m cfindi.bench.swarm_procs mocks N FIRST COUNT SHM`` runs vehicles FIRST..FIRST+COUNT-1
of an N-vehicle world (SHM: the name of its shared-memory block, "-" for a world of its own),
prints ``{"uris": [...], "pid": P}``, records
every log packet's send time, and on the stdin line ``dump`` prints ``{"sends": [[[block, ts,
t_send], ...] per mock], "cpu_s": ..., "min_separation_m": ...}`` and exits.
``python -m cfindi.bench.swarm_procs fly URI HOVER_S`` flies the offboard hover of
:func:`hover_mission` and prints ``{"timing": rows, "loop": {...}, "status": ..., "cpu_s": ...}``.
"""
from __future__ import annotations

import json
import os
import sys


def hover_mission(hover_s: float, name: str = "bench_swarm"):
    from cfindi.mission.spec import mission_from_dict

    return mission_from_dict({"mission": {"name": name, "mode": "offboard",
                                          "gains": "firmware_like",
                                          "safety": {"stale_s": 0.45}}, "steps": [
        {"type": "arm"}, {"type": "takeoff", "height": 0.5, "duration": 1.5, "hold": 1.0},
        {"type": "hover", "duration": hover_s}, {"type": "land", "duration": 1.5}]},
        source="bench")


def _cpu() -> float:
    t = os.times()
    return t.user + t.system


def _mocks(n: int, first: int, count: int, shm: str) -> int:
    from cfindi import frames
    from cfindi.bench.swarm import grid_ned
    from cfindi.mock import start_many
    from cfindi.mock import World

    starts = [tuple(float(c) for c in frames.ned_to_enu(p)) for p in grid_ned(n)]
    world = None if shm == "-" else World(n, shm_name=shm, create=False)
    ms = start_many(count, base_port=0, speed="realtime", starts=starts[first:first + count],
                    seed=1 + first, world=world, world_first=first)
    for m in ms:
        m.server.call(m.server.record_log_sends)
    print(json.dumps({"uris": [m.uri for m in ms], "pid": os.getpid()}), flush=True)
    c0 = _cpu()
    for line in sys.stdin:
        if line.strip() == "dump":
            sends = [m.server.call(lambda m=m: [list(r) for r in (m.server.log_sends or ())])
                     for m in ms]
            rec = ms[0].world.min_separation if ms[0].world is not None else None
            print(json.dumps({"sends": sends, "cpu_s": _cpu() - c0,
                              "min_separation_m": None if rec is None else rec.distance
                              if rec.distance != float("inf") else None}), flush=True)
            break
    for m in ms:
        m.stop()
    if world is not None:
        world.close()
    return 0


def _fly(uri: str, hover_s: float) -> int:
    import logging

    from cfindi.link import Vehicle
    from cfindi.mission.runner import MissionRunner

    logging.getLogger("cflib").setLevel(logging.CRITICAL)
    v = Vehicle(uri, cache_dir=False)
    v.reconnect(timeout=60.0, attempt_timeout=2.0)
    print(json.dumps({"ready": True}), flush=True)
    sys.stdin.readline()  # "go": every vehicle connected, fly together
    c0 = _cpu()
    runner = MissionRunner(hover_mission(hover_s), vehicle=v)
    rep = runner.run()
    cpu = _cpu() - c0
    timing = runner.flight.ctrl.timing().tolist() if runner.flight is not None else []
    v.close()
    print(json.dumps({"timing": timing, "loop": rep.loop, "status": rep.status,
                      "reason": rep.reason, "cpu_s": cpu, "duration_s": rep.duration_s}),
          flush=True)
    return 0


if __name__ == "__main__":
    if sys.argv[1] == "mocks":
        sys.exit(_mocks(int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]))
    sys.exit(_fly(sys.argv[2], float(sys.argv[3])))
