"""Fly N vehicles from one host: one single-vehicle mission runner per vehicle, one monitor.

    from cfindi.swarm import SwarmRunner, load_swarm_mission
    rep = SwarmRunner(load_swarm_mission("missions/swarm/pair.toml"), out_dir="out/pair").run()
    runner.cancel()            # any thread: every vehicle lands ("land all", Ctrl-C)
    runner.emergency_stop()    # motors off on every vehicle, latched

Sequence: connect every vehicle (in parallel) -> preflight (shared link budget per radio, each
vehicle's estimate near its declared start, start separations) -> one
:class:`~cfindi.swarm.member.MemberRunner` thread per vehicle (its own onboard/offboard loop,
failsafes, flight log and report: the single-vehicle code) -> the monitor, at ``monitor_hz``:

* two estimated positions closer than ``min_separation``: EVERY vehicle goes into its failsafe
  (hover at its position, then land);
* one vehicle in a failsafe of its own (link loss, stale telemetry, geofence, tumble): that
  vehicle fails safe by itself; the others hold where they are for ``hold_s`` and then land.

The offboard loops run as threads of this interpreter: each loop step runs on its vehicle's
cflib receive thread (~0.1 ms of compiled code + one UDP send). ``cfindi bench swarm`` measured
that against one process per vehicle (docs/swarm.md).
"""
from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from cfindi.errors import ConfigError, LinkError
from cfindi.link.events import Signal
from cfindi.swarm.gate import StepGate
from cfindi.swarm.member import MemberRunner
from cfindi.swarm.preflight import check_positions, read_position, shared_budget, vehicle_budget
from cfindi.swarm.report import SwarmReport
from cfindi.swarm.spec import SwarmMission

_log = logging.getLogger(__name__)


def closest_pair(pos: dict[str, np.ndarray]) -> tuple[float, str, str] | None:
    """Smallest distance [m] between two of the given positions and the pair (None: < 2)."""
    names = list(pos)
    best = None
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            d = float(np.linalg.norm(pos[a] - pos[b]))
            if best is None or d < best[0]:
                best = (d, a, b)
    return best


class SwarmRunner:
    """Run ``swarm`` (see :mod:`cfindi.swarm.spec`); ``uris`` replaces the file's URIs."""

    def __init__(self, swarm: SwarmMission, *, uris: list[str] | None = None,
                 mode: str | None = None, out_dir: str | Path | None = None,
                 connect_timeout: float = 10.0, monitor_hz: float = 50.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.swarm = swarm.with_uris(uris) if uris is not None else swarm
        self.mode = mode
        self.out_dir = None if out_dir is None else Path(out_dir)
        self.connect_timeout = connect_timeout
        self.period = 1.0 / monitor_hz
        self.clock = clock
        self.report = SwarmReport(self.swarm.name, min_separation_m=self.swarm.min_separation)
        #: (vehicle name, Progress) of every member, and the swarm's own ("swarm", text)
        self.progress: Signal = Signal("swarm.progress")
        self.members: list[MemberRunner] = []
        self.gate = StepGate()
        self._cancel = threading.Event()
        self._estop = threading.Event()
        self._tripped = False
        self._handled: set[str] = set()
        self._t0 = clock()
        self._vehicles: dict = {}
        self.landing: set[str] = set()  #: vehicles asked to land (land all / land one)
        self.estopped: set[str] = set()  #: vehicles emergency-stopped one by one

    # -- control (any thread) -----------------------------------------------------------------
    def cancel(self) -> None:
        """Land all: every vehicle skips its remaining steps and lands."""
        self._cancel.set()
        self.landing.update(s.name for s in self.swarm.vehicles)
        for m in list(self.members):
            m.cancel()
        self.gate.wake()

    def land(self, name: str) -> None:
        """Land vehicle ``name`` only (its remaining steps are skipped; nobody waits for it at
        a barrier any more; the others fly on)."""
        m = self._member(name)
        self.landing.add(name)
        if m is not None:
            m.cancel()
            self.gate.leave(name)

    def emergency_stop(self, name: str | None = None) -> None:
        """Motors off now (latched) on every vehicle, or on vehicle ``name`` only (which then
        counts as a vehicle in its own failsafe: the others hold, then land)."""
        if name is not None:
            m = self._member(name)
            self.estopped.add(name)
            if m is not None:
                m.emergency_stop()
                self.gate.leave(name)
            elif name in self._vehicles:  # still connecting / in preflight
                self._vehicles[name].emergency_stop()
            return
        self._estop.set()
        self._cancel.set()
        for m in list(self.members):
            m.emergency_stop()
        if not self.members:  # still connecting / in preflight: straight to the vehicles
            for v in list(self._vehicles.values()):
                v.emergency_stop()
        self.gate.wake()

    def _member(self, name: str) -> MemberRunner | None:
        if name not in {s.name for s in self.swarm.vehicles}:
            raise ConfigError(f"no vehicle {name!r} in swarm {self.swarm.name}")
        return next((m for m in list(self.members) if m.name == name), None)

    def _say(self, text: str) -> None:
        self.progress.emit("swarm", text)

    def _event(self, text: str, **kw) -> None:
        self.report.events.append({"t": self.clock() - self._t0, "text": text, **kw})
        self._say(text)

    # -- the run ------------------------------------------------------------------------------
    def run(self) -> SwarmReport:
        """Fly every vehicle; never raises for flight problems (they end up in the report)."""
        rep = self.report
        self._t0 = self.clock()
        try:
            self._connect_all()
            self._preflight()
            self._fly()
            if rep.status == "running":
                rep.status = self._overall()
        except ConfigError as exc:
            rep.status, rep.reason = "refused", str(exc)
            self._say(f"refused: {exc}")
        except LinkError as exc:
            if self.members:  # the members fly: they handle their own links; land all
                self._error(exc)
            else:  # a link lost while connecting / in preflight: nothing was flown
                rep.status, rep.reason = "refused", f"nothing flown: {exc}"
                self._say(f"refused: {rep.reason}")
        except Exception as exc:  # noqa: BLE001 - the report says it; every vehicle lands
            self._error(exc)
        finally:
            rep.duration_s = self.clock() - self._t0
            self._finish()
        return rep

    def _error(self, exc: Exception) -> None:
        self.report.status, self.report.reason = "error", f"{type(exc).__name__}: {exc}"
        _log.error("swarm error", exc_info=exc)
        self.cancel()
        for m in self.members:
            m.join(60.0)

    def _connect_all(self) -> None:
        from cfindi.link.vehicle import Vehicle

        errors: dict[str, str] = {}

        def one(spec) -> None:
            try:
                v = Vehicle(spec.uri)
                self._vehicles[spec.name] = v
                v.connect(self.connect_timeout)
            except Exception as exc:  # noqa: BLE001 - collected: refused below
                errors[spec.name] = f"{type(exc).__name__}: {exc}"

        self._say(f"connecting {len(self.swarm.vehicles)} vehicle(s)")
        ts = [threading.Thread(target=one, args=(s,), daemon=True) for s in self.swarm.vehicles]
        for t in ts:
            t.start()
        for t in ts:
            t.join(self.connect_timeout + 5.0)
        if errors or len(self._vehicles) != len(self.swarm.vehicles):
            raise ConfigError("could not connect: " + "; ".join(
                f"{n}: {e}" for n, e in errors.items()) or "timeout")

    def _preflight(self) -> None:
        sw, rep = self.swarm, self.report
        budgets = {s.name: (s.uri, vehicle_budget(self._vehicles[s.name],
                                                  s.mission.telemetry_rate_hz))
                   for s in sw.vehicles}
        sb = shared_budget(budgets)
        rep.budget = sb.links
        rep.preflight += sb.lines()
        for line in sb.lines():
            self._say(line)
        if not sb.ok:
            raise ConfigError("shared link budget exceeded: " + "; ".join(sb.lines()))
        est = {s.name: read_position(self._vehicles[s.name]) for s in sw.vehicles}
        problems = check_positions(est, {s.name: s.start_ned for s in sw.vehicles},
                                   sw.start_tol, sw.min_separation)
        rep.preflight += [f"{n} estimated at {np.round(p, 3).tolist()} m NED"
                          for n, p in est.items()]
        if problems:
            raise ConfigError("preflight: " + "; ".join(problems))
        self._say("preflight OK: every vehicle at its start, separations above "
                  f"{sw.min_separation:g} m")

    def _fly(self) -> None:
        sw = self.swarm
        for s in sw.vehicles:
            out = None if self.out_dir is None else self.out_dir / s.name
            m = MemberRunner(s, self.gate, reach_tol=sw.reach_tol, reach_timeout=sw.reach_timeout,
                             vehicle=self._vehicles[s.name], mode=self.mode, out_dir=out,
                             clock=self.clock)
            m.progress.connect(lambda p, n=s.name: self.progress.emit(n, p))
            if s.name in self.landing:  # asked to land before its flight began
                m.cancel()
            self.members.append(m)
        if self._cancel.is_set():
            return
        for m in self.members:
            m.start()
        while any(m._thread is not None and m._thread.is_alive() for m in self.members):
            self._monitor_step()
            time.sleep(self.period)

    def _monitor_step(self) -> None:
        now = self.clock()
        pos = {m.name: p for m in self.members
               if (p := m.estimated_position()) is not None}
        best = closest_pair(pos)
        rep = self.report
        if best is not None:
            d, a, b = best
            if d < rep.closest_estimated_m:
                rep.closest_estimated_m, rep.closest_pair = d, (a, b)
            if d < self.swarm.min_separation and not self._tripped:
                self._tripped = True
                self._event(f"separation {d:.3f} m between {a} and {b} < "
                            f"{self.swarm.min_separation:g} m: every vehicle fails safe",
                            kind="separation", pair=[a, b], distance_m=d)
                for m in self.members:
                    if m.flight is not None:
                        m.flight.ctrl.request_failsafe(f"swarm separation {d:.2f} m "
                                                       f"({a}/{b})", now)
                    self.gate.leave(m.name)
        if self._tripped:
            return
        for m in self.members:
            died = (m._thread is not None and not m._thread.is_alive()
                    and m.report.status in ("error", "aborted"))
            if m.name in self._handled or not (m.in_failsafe or died):
                continue
            self._handled.add(m.name)
            self.gate.leave(m.name)
            why = (m.flight.ctrl.safety.reason if m.in_failsafe else
                   f"{m.report.status}: {m.report.reason}")
            self._event(f"{m.name} failsafe ({why}): it lands by itself; the others hold "
                        f"{self.swarm.hold_s:g} s, then land", kind="vehicle_failsafe",
                        vehicle=m.name, reason=why)
            for o in self.members:
                if o is not m and not o.in_failsafe:
                    o.hold(self.swarm.hold_s, f"{m.name}: {why}")

    def _overall(self) -> str:
        st = [m.report.status for m in self.members]
        if self._estop.is_set() or self._tripped or self.estopped or "aborted" in st:
            return "aborted"
        if self._cancel.is_set() or "cancelled" in st:  # land all / one vehicle landed
            return "cancelled"
        return "completed" if all(s == "completed" for s in st) else "aborted"

    def _finish(self) -> None:
        rep = self.report
        for m in self.members:
            m.join(30.0)
            rep.vehicles[m.name] = m.report
            rep.notes[m.name] = list(m.notes)
        if rep.status in ("aborted",) and not rep.reason:
            rep.reason = "; ".join(e["text"] for e in rep.events) or "; ".join(
                f"{n}: {r.reason}" for n, r in rep.vehicles.items() if r.reason)
        for v in self._vehicles.values():
            try:
                v.close()
            except Exception:  # noqa: BLE001
                pass
        if self.out_dir is not None:
            rep.write(self.out_dir)
