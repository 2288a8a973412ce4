"""Ports 3 and 7: legacy RPYT commander (fw ``crtp_commander_rpyt.c``) and the generic
commander (fw ``crtp_commander_generic.c``): setpoint decoders (7:0) and meta commands (7:1).

Decoders build a :class:`cfindi.mock.setpoint.Setpoint` in firmware units and hand it to the vehicle
at priority CRTP. Packets of the wrong length for their type are ignored (fw: the decoder is
only called when the size matches), so no state changes on malformed input.
"""
from __future__ import annotations

import math
import struct

from cfindi.frames import quat_decompress
from cfindi.mock.crtp import Port
from cfindi.mock.setpoint import ABS, VELOCITY, Setpoint

(STOP, VEL_WORLD_LEGACY, ZDIST_LEGACY, CPPM_EMU, ALT_HOLD, HOVER_LEGACY, FULL_STATE, POSITION,
 VEL_WORLD, ZDIST, HOVER, MANUAL) = range(12)
META_NOTIFY_SETPOINT_STOP = 0

_F4 = struct.Struct("<ffff")
_FULL = struct.Struct("<hhhhhhhhhIhhh")
_MANUAL = struct.Struct("<fffHB")
_RPYT = struct.Struct("<fffH")


def _finite(*v: float) -> bool:
    return all(math.isfinite(x) for x in v)


def decode_generic(data: bytes) -> Setpoint | None:
    """Setpoint for a 7:0 payload ``[type, ...]``, or None if unknown/malformed."""
    if not data:
        return None
    t, body = data[0], data[1:]
    sp = Setpoint(source=f"generic{t}")
    if t == STOP:
        return sp if not body else None
    if t in (VEL_WORLD_LEGACY, VEL_WORLD, ZDIST_LEGACY, ZDIST, HOVER_LEGACY, HOVER, ALT_HOLD,
             POSITION):
        if len(body) != _F4.size:
            return None
        a, b, c, d = _F4.unpack(body)
        if not _finite(a, b, c, d):
            return None
        yawrate = -c if t in (VEL_WORLD_LEGACY, ZDIST_LEGACY, HOVER_LEGACY) else c
        if t in (VEL_WORLD_LEGACY, VEL_WORLD):
            sp.mode_x = sp.mode_y = sp.mode_z = VELOCITY
            sp.velocity = [a, b, c]
            sp.mode_yaw = VELOCITY
            sp.attitude_rate[2] = -d if t == VEL_WORLD_LEGACY else d
        elif t in (ZDIST_LEGACY, ZDIST):
            sp.mode_z = ABS
            sp.position[2] = d
            sp.mode_roll = sp.mode_pitch = ABS
            sp.attitude[0], sp.attitude[1] = a, b
            sp.mode_yaw = VELOCITY
            sp.attitude_rate[2] = yawrate
        elif t in (HOVER_LEGACY, HOVER):
            sp.mode_z = ABS
            sp.position[2] = d
            sp.mode_x = sp.mode_y = VELOCITY
            sp.velocity[0], sp.velocity[1] = a, b
            sp.velocity_body = True
            sp.mode_yaw = VELOCITY
            sp.attitude_rate[2] = yawrate
        elif t == ALT_HOLD:
            sp.mode_z = VELOCITY
            sp.velocity[2] = d
            sp.mode_roll = sp.mode_pitch = ABS
            sp.attitude[0], sp.attitude[1] = a, b
            sp.mode_yaw = VELOCITY
            sp.attitude_rate[2] = c
        else:  # POSITION
            sp.mode_x = sp.mode_y = sp.mode_z = ABS
            sp.position = [a, b, c]
            sp.mode_yaw = ABS
            sp.attitude[2] = d
        return sp
    if t == FULL_STATE:
        if len(body) != _FULL.size:
            return None
        v = _FULL.unpack(body)
        sp.mode_x = sp.mode_y = sp.mode_z = ABS
        sp.position = [v[0] / 1000.0, v[1] / 1000.0, v[2] / 1000.0]
        sp.velocity = [v[3] / 1000.0, v[4] / 1000.0, v[5] / 1000.0]
        sp.acceleration = [v[6] / 1000.0, v[7] / 1000.0, v[8] / 1000.0]
        sp.mode_quat = ABS
        sp.quat = list(quat_decompress(v[9]))
        sp.attitude_rate = [math.degrees(r / 1000.0) for r in v[10:13]]  # mrad/s -> deg/s
        return sp
    if t == MANUAL:
        if len(body) != _MANUAL.size:
            return None
        roll, pitch, yawrate, thrust, rate = _MANUAL.unpack(body)
        if not _finite(roll, pitch, yawrate):
            return None
        if rate:
            sp.mode_roll = sp.mode_pitch = VELOCITY
            sp.attitude_rate[0], sp.attitude_rate[1] = roll, pitch
        else:
            sp.mode_roll = sp.mode_pitch = ABS
            sp.attitude[0], sp.attitude[1] = roll, pitch
        sp.mode_yaw = VELOCITY
        sp.attitude_rate[2] = yawrate
        sp.thrust = float(thrust)  # fw manualDecoder: no cap here
        return sp
    return None  # cppm emulation (3) needs the cppm.* params: see decode_cppm


def decode_cppm(data: bytes, scale: dict[str, float]) -> Setpoint | None:
    """Generic type 3 (fw cppmEmuDecoder): header (low nibble = number of aux channels), then
    roll, pitch, yaw, thrust and aux channels, u16 1000..2000 each. ``scale``: the cppm.*
    params (angRoll, angPitch [deg], rateRoll, ratePitch, rateYaw [deg/s])."""
    if len(data) < 10:
        return None
    n_aux = data[1] & 0x0F
    if n_aux > 10 or len(data) - 1 != 9 + 2 * n_aux:
        return None
    ch = struct.unpack_from(f"<{4 + n_aux}H", data, 2)
    level = not (n_aux >= 1 and ch[4] < 1500)  # aux 0 low: self-levelling off
    unit = lambda v, mid, rng: (v - mid) / rng  # noqa: E731
    sp = Setpoint(source="generic3")
    sp.mode_yaw = VELOCITY
    sp.mode_roll = sp.mode_pitch = ABS if level else VELOCITY
    if level:
        sp.attitude[0] = -unit(ch[0], 1500, 500) * scale["angRoll"]
        sp.attitude[1] = -unit(ch[1], 1500, 500) * scale["angPitch"]
    else:
        sp.attitude_rate[0] = -unit(ch[0], 1500, 500) * scale["rateRoll"]
        sp.attitude_rate[1] = -unit(ch[1], 1500, 500) * scale["ratePitch"]
    sp.attitude_rate[2] = -unit(ch[2], 1500, 500) * scale["rateYaw"]
    sp.thrust = max(0.0, unit(ch[3], 1000, 1000) * 65535.0)
    return sp


class CommanderService:
    """Registered for port 3 (RPYT) and port 7 (generic + meta)."""

    port = Port.SETPOINT_GENERIC
    ports = (Port.SETPOINT, Port.SETPOINT_GENERIC)

    def __init__(self, vehicle) -> None:
        self.vehicle = vehicle

    def handle_port(self, port: int, ch: int, data: bytes, out) -> None:
        if port == Port.SETPOINT:
            if ch == 0 and len(data) == _RPYT.size:
                roll, pitch, yawrate, thrust = _RPYT.unpack(data)
                if _finite(roll, pitch, yawrate):
                    self.vehicle.rpyt(roll, pitch, yawrate, thrust)
            return
        if ch == 0:
            if data[:1] == bytes((CPPM_EMU,)):
                p = self.vehicle.params
                sp = decode_cppm(data, {k: p.get("cppm." + k) for k in (
                    "angRoll", "angPitch", "rateRoll", "ratePitch", "rateYaw")})
            else:
                sp = decode_generic(data)
            if sp is not None:
                self.vehicle.crtp_setpoint(sp)
        elif ch == 1 and len(data) == 5 and data[0] == META_NOTIFY_SETPOINT_STOP:
            self.vehicle.notify_setpoint_stop(struct.unpack_from("<I", data, 1)[0])

    def handle(self, ch: int, data: bytes, out) -> None:
        self.handle_port(Port.SETPOINT_GENERIC, ch, data, out)
