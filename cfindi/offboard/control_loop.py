"""One flight's control loop, built the same way for missions and interactive flights.

:func:`build_outer_loop` (gain set name or object -> checked gains at the loop rate, thrust map,
:class:`~cfindi.control.indi_outer.ThesisOuterLoop`), :func:`select_onboard_indi` (the firmware
INDI the offboard attitude setpoints / onboard position setpoints fly on) and
:class:`ControlLoop` (telemetry stream + :class:`ReferenceTrack` + :class:`FlightController`) are
used by :class:`cfindi.mission.MissionRunner` and :class:`cfindi.offboard.session.FlightSession`.
"""
from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cfindi.errors import CfindiError, LinkError
from cfindi.fw import link_names as N
from cfindi.offboard.controller import STATE_VARS, FlightController
from cfindi.offboard.reference import ReferenceTrack
from cfindi.offboard.safety import SafetyConfig
from cfindi.offboard.thrust import ThrustMap


@dataclass(frozen=True)
class OuterLoopSetup:
    """What the offboard mode flies with: the outer loop, its thrust map, the gains in force
    (at the loop rate) and a one-line ``label`` saying which gains (for reports and the GUI)."""

    outer: Any  #: cfindi.control.indi_outer.ThesisOuterLoop
    thrust_map: ThrustMap
    gains: Any  #: cfindi.control.gains.ThesisGains
    label: str


def build_outer_loop(gains: Any, *, vehicle_name: str = "cf21", rate_hz: float = 100.0,
                     thrust_map: str | Path | None = None) -> OuterLoopSetup:
    """Thesis outer loop at ``rate_hz`` [Hz] for vehicle ``vehicle_name``.

    Args:
        gains: a gain-set name of ``cfindi/control/data/gains.toml``, a
            :class:`~cfindi.control.gains.ThesisGains`, or None (``firmware_like``); refused
            (ConfigError) outside :data:`cfindi.control.gains.OUTER_GAIN_RANGES`.
        thrust_map: identification TOML with ``K_cmd`` [m/s^2 per unit], or None (the vehicle's
            motor map).
    """
    from cfindi.control.gains import describe_outer_gains, resolve_gains
    from cfindi.control.indi_outer import ThesisOuterLoop
    from cfindi.offboard.thrust import default_thrust_map, load_thrust_map
    from cfindi.params.vehicle import load_vehicle

    vp = load_vehicle(vehicle_name)
    g = resolve_gains(gains).with_(outer_rate_hz=rate_hz, inner_rate_hz=500.0)
    tmap = (load_thrust_map(thrust_map, vp.mass) if thrust_map is not None
            else default_thrust_map(vehicle_name))
    outer = ThesisOuterLoop(g, vp.mass, vp.max_thrust(), vp.motor_tau, vp.gravity)
    label = f"{describe_outer_gains(g)} (outer loop at {rate_hz:g} Hz)"
    return OuterLoopSetup(outer, tmap, g, label)


def select_onboard_indi(vehicle: Any) -> None:
    """Both modes fly on the firmware INDI (offboard: its inner loop tracks our attitude
    setpoints): ``ctrlINDI.outerLoopActive = 1`` then ``stabilizer.controller = 3`` (read back)."""
    vehicle.params.set(N.OUTER_LOOP_ACTIVE, 1)
    vehicle.params.set(N.CONTROLLER, N.CONTROLLER_INDI)


class ControlLoop:
    """Telemetry stream + reference + flight controller of one flight (not started yet).

    Subscribes ``names`` (at least :data:`STATE_VARS`) at ``rate_hz`` and waits for the first
    sample (LinkError after 2 s); the controller starts on the ground (``ground_idle``: stop
    setpoints until a take-off releases it). :meth:`start` attaches it to the vehicle's setpoint
    streamer; :meth:`close` detaches it and releases the stream of setpoints.
    """

    def __init__(self, vehicle: Any, *, mode: str, setup: OuterLoopSetup | None,
                 safety: SafetyConfig | None, rate_hz: float = 100.0,
                 names: Sequence[str] = STATE_VARS, name: str = "flight",
                 clock: Callable[[], float] | None = None) -> None:
        from cfindi.clock import as_clock

        self.clock = as_clock(clock if clock is not None else getattr(vehicle, "clock", None))
        self.vehicle = vehicle
        self.setup = setup
        self.stream = vehicle.telemetry.subscribe(list(names), rate_hz, name=name)
        if not self.clock.wait_for(lambda: self.stream.sequence > 0, 2.0):
            self.stream.stop()
            raise LinkError("no telemetry within 2 s")
        self.reference = ReferenceTrack()
        self.ctrl = FlightController(vehicle, self.stream, mode=mode, reference=self.reference,
                                     outer=None if setup is None else setup.outer,
                                     thrust_map=None if setup is None else setup.thrust_map,
                                     safety=safety, rate_hz=rate_hz, clock=self.clock)
        # ramps never move the reference faster than the fence's design speed
        self.reference.speed_max = self.ctrl.safety_cfg.speed_max
        self.ctrl.ground_idle = True

    def start(self, timeout: float = 2.0) -> None:
        """Attach the controller and wait until it has decoded a state (LinkError otherwise)."""
        ready = threading.Event()

        def seen(_sample: Any) -> None:  # connected after the controller: runs after its step
            if self.ctrl.state is not None:
                ready.set()

        self.ctrl.start()
        self.stream.on_sample.connect(seen)
        try:
            if not self.clock.wait_for(ready.is_set, timeout, wake=ready):
                raise LinkError(f"the flight controller received no state within {timeout:g} s")
        finally:
            self.stream.on_sample.disconnect(seen)

    def close(self, *, stop_stream: bool = False) -> None:
        """Detach the controller, release the setpoint stream (unless emergency-stopped: the
        stop stays latched), optionally stop the telemetry stream (never raises for a dead link)."""
        self.ctrl.stop()
        streamer = self.vehicle.streamer
        if streamer is not None and not streamer.estopped:
            streamer.release()
        if stop_stream:
            try:
                self.stream.stop()
            except CfindiError:
                pass


def reconnect_in_background(vehicle: Any, say: Callable[[str, str], None]) -> threading.Thread:
    """After a link loss: reconnect on a thread (1 s attempts, 5 s in all, best effort) so a
    failsafe landing can be commanded before the firmware's 2 s setpoint watchdog stops the
    motors. ``say(kind, text)`` reports the outcome (kind "info" or "failsafe")."""
    def _again() -> None:
        try:
            vehicle.reconnect(timeout=5.0, attempt_timeout=1.0)
            say("info", "link re-established: continuing the failsafe landing")
        except CfindiError as exc:
            say("failsafe", f"reconnect failed: {exc}")

    t = threading.Thread(target=_again, name="cfindi-reconnect", daemon=True)
    t.start()
    return t
