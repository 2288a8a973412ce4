"""Flight commands of a :class:`~cfindi.link.vehicle.Vehicle`: arming through the supervisor,
high-level commander take-off / go_to / land, emergency stop. SI and NED in, frames converted in
:mod:`cfindi.frames`. Each call returns once the packet is sent (the HL commander plans on board).
"""
from __future__ import annotations

import abc
import logging
import threading
import time
from typing import TYPE_CHECKING

import numpy as np

from cfindi.errors import LinkError

if TYPE_CHECKING:
    from cflib.crazyflie import Crazyflie

    from cfindi.link.streamer import SetpointStreamer

_log = logging.getLogger(__name__)

#: cflib supervisor bitfield bit -> name (cflib ``supervisor.py`` BIT_*)
SUPERVISOR_BITS: dict[int, str] = {
    0: "can_be_armed", 1: "is_armed", 2: "auto_armed", 3: "can_fly", 4: "is_flying",
    5: "is_tumbled", 6: "is_locked", 7: "is_crashed", 8: "hl_control_active",
    9: "hl_traj_finished", 10: "hl_control_disabled",
}


SUPERVISOR_TIMEOUT_S = 0.2  #: wait for one supervisor bitfield answer [s] (as cflib's read)
SUPERVISOR_MIN_PROTOCOL = 12  #: CRTP protocol version with the supervisor port (cflib)


def read_supervisor_bits(cf: Crazyflie, timeout: float = SUPERVISOR_TIMEOUT_S) -> int:
    """One fresh supervisor bitfield read over the link (request -> answer within ``timeout``).

    Raises:
        LinkError: the firmware reports no supervisor port, or no answer arrived in time.
    """
    from cflib.crtp.crtpstack import CRTPPacket, CRTPPort
    from cflib.crazyflie import supervisor as sv

    version = cf.platform.get_protocol_version()
    if version < SUPERVISOR_MIN_PROTOCOL:
        raise LinkError(f"the firmware (CRTP protocol {version}) has no supervisor port: "
                        "its arming/flying state is unknown")
    got = threading.Event()
    bits: list[int] = []
    answer = 0x80 | sv.CMD_GET_STATE_BITFIELD

    def on_packet(pk: CRTPPacket) -> None:
        if pk.channel == sv.SUPERVISOR_CH_INFO and len(pk.data) >= 2 and pk.data[0] == answer:
            bits.append(int.from_bytes(bytes(pk.data[1:]), byteorder="little"))
            got.set()

    cf.add_port_callback(CRTPPort.SUPERVISOR, on_packet)
    try:
        pk = CRTPPacket()
        pk.set_header(CRTPPort.SUPERVISOR, sv.SUPERVISOR_CH_INFO)
        pk.data = [sv.CMD_GET_STATE_BITFIELD]
        cf.send_packet(pk)
        if not got.wait(timeout):
            raise LinkError(f"no supervisor state within {timeout:.2f} s (state unknown)")
    finally:
        cf.remove_port_callback(CRTPPort.SUPERVISOR, on_packet)
    return bits[-1]


class VehicleCommands(abc.ABC):
    """Mixin: needs ``require_cf()``, ``cf`` and ``streamer`` from the Vehicle."""

    cf: Crazyflie | None
    streamer: SetpointStreamer | None

    @abc.abstractmethod
    def require_cf(self) -> Crazyflie:
        """The connected cflib Crazyflie (raises LinkError when not connected)."""

    def supervisor_state(self, timeout: float = SUPERVISOR_TIMEOUT_S) -> dict[str, bool]:
        """Supervisor state bits, freshly read (one request, waits up to ``timeout`` [s]).

        Unknown is never "all clear": cflib's ``read_bitfield`` answers 0 ("not flying") on a
        timed-out read and on firmware without the supervisor port, so the request is sent
        and its answer awaited here (cflib's public port-callback API).

        Raises:
            LinkError: no answer within ``timeout``, or the firmware has no supervisor port.
        """
        bits = read_supervisor_bits(self.require_cf(), timeout)
        return {name: bool(bits >> b & 1) for b, name in SUPERVISOR_BITS.items()}

    def arm(self, *, timeout: float = 1.0) -> None:
        """Arm through the supervisor and wait until it reports armed.

        Raises:
            LinkError: the supervisor did not report armed within ``timeout`` [s].
        """
        cf = self.require_cf()
        cf.supervisor.send_arming_request(True)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                state = self.supervisor_state(min(SUPERVISOR_TIMEOUT_S,
                                                  max(0.01, deadline - time.monotonic())))
            except LinkError:
                continue  # one lost answer: ask again until the deadline
            if state["is_armed"]:
                return
            if state["is_locked"] or state["is_crashed"]:
                raise LinkError(f"cannot arm: supervisor is {'locked' if state['is_locked'] else 'crashed'}"
                                " (reboot / recover the vehicle)")
        raise LinkError(f"supervisor did not report armed within {timeout:.1f} s")

    def disarm(self) -> None:
        """Disarm through the supervisor (motors can no longer run)."""
        self.require_cf().supervisor.send_arming_request(False)

    def recover(self) -> None:
        """Crash recovery request through the supervisor."""
        self.require_cf().supervisor.send_crash_recovery_request()

    def _handover_to_hl(self) -> None:
        if self.streamer is not None and self.streamer.streaming:
            self.streamer.release()  # notify_setpoint_stop: HL commander may take over

    def takeoff(self, height: float, duration: float, *, yaw: float | None = None) -> None:
        """HL commander take-off to ``height`` [m above the world origin, positive up], in
        ``duration`` [s]; ``yaw`` [rad NED] or None to keep the current heading."""
        from cfindi import frames

        if not (0.0 < height < 10.0 and duration > 0.0):
            raise ValueError(f"takeoff height {height} m / duration {duration} s out of range")
        self._handover_to_hl()
        hl = self.require_cf().high_level_commander
        hl.takeoff(float(height), float(duration), yaw=None if yaw is None else float(frames.ned_yaw_to_enu(yaw)))

    def land(self, duration: float, *, height: float = 0.0) -> None:
        """HL commander landing to ``height`` [m, up] in ``duration`` [s]."""
        self._handover_to_hl()
        self.require_cf().high_level_commander.land(float(height), float(duration), yaw=None)

    def go_to(self, pos_ned: tuple[float, float, float], yaw: float, duration: float, *,
              relative: bool = False) -> None:
        """HL commander go_to a NED position [m] with heading ``yaw`` [rad NED] in ``duration`` [s]."""
        from cfindi import frames

        p = np.asarray(pos_ned, float)
        if p.shape != (3,) or not np.all(np.isfinite(p)) or not np.isfinite(yaw) or duration <= 0:
            raise ValueError(f"go_to target must be 3 finite numbers, finite yaw, duration > 0: {pos_ned}")
        self._handover_to_hl()
        x, y, z = frames.ned_to_enu(p)
        self.require_cf().high_level_commander.go_to(float(x), float(y), float(z),
                                                     float(frames.ned_yaw_to_enu(yaw)), float(duration),
                                                     relative=relative)

    def stop_motors(self) -> None:
        """Controlled motor stop: stop setpoint (low level) + HL stop. Not latched."""
        cf = self.require_cf()
        if self.streamer is not None:
            self.streamer.release()
        cf.commander.send_stop_setpoint()
        cf.high_level_commander.stop()

    def emergency_stop(self) -> None:
        """Motors off NOW and latched (supervisor emergency stop + stop setpoints). Never raises,
        never blocks; works from any thread, including signal handlers."""
        try:
            if self.streamer is not None:
                self.streamer.emergency_stop()
            elif self.cf is not None and self.cf.link is not None:
                self.cf.supervisor.send_emergency_stop()
                self.cf.commander.send_stop_setpoint()
        except Exception as exc:  # noqa: BLE001 - must never raise
            _log.error("emergency stop: %s", exc)
