"""Port 8, high-level commander (fw ``crtp_commander_high_level.c``).

Every command is answered on 8:0 with ``[cmd, byte1, byte2, ret]`` as the firmware does
(cflib does not listen). Group mask rule: a command applies if its mask is 0 or shares a bit
with ``hlCommander.groupmask``. Malformed lengths are ignored.
"""
from __future__ import annotations

import math
import struct

from cfindi.mock.crtp import EINVAL, Port

(SET_GROUP_MASK, TAKEOFF, LAND, STOP, GO_TO, START_TRAJECTORY, DEFINE_TRAJECTORY, TAKEOFF_2,
 LAND_2, TAKEOFF_VEL, LAND_VEL, SPIRAL, GO_TO_2, START_TRAJECTORY_2) = range(14)
ENOEXEC = 8

_LAYOUT: dict[int, struct.Struct] = {
    SET_GROUP_MASK: struct.Struct("<B"),
    STOP: struct.Struct("<B"),
    GO_TO: struct.Struct("<BBfffff"),
    START_TRAJECTORY: struct.Struct("<BBBBf"),
    DEFINE_TRAJECTORY: struct.Struct("<BBBIB"),
    TAKEOFF_2: struct.Struct("<BffBf"),
    LAND_2: struct.Struct("<BffBf"),
    TAKEOFF_VEL: struct.Struct("<BfBfBf"),
    LAND_VEL: struct.Struct("<BfBfBf"),
    SPIRAL: struct.Struct("<BBBfffff"),
    GO_TO_2: struct.Struct("<BBBfffff"),
    START_TRAJECTORY_2: struct.Struct("<BBBBBf"),
}


class HighLevelService:
    port = Port.SETPOINT_HL

    def __init__(self, vehicle) -> None:
        self.vehicle = vehicle

    def handle(self, ch: int, data: bytes, out) -> None:
        if ch != 0 or not data:
            return
        cmd = data[0]
        layout = _LAYOUT.get(cmd)
        if layout is None or len(data) - 1 != layout.size:
            ret = ENOEXEC
        else:
            vals = layout.unpack(data[1:])
            if any(isinstance(v, float) and not math.isfinite(v) for v in vals):
                ret = EINVAL
            else:
                ret = self._run(cmd, vals)
        b = (data + b"\0\0")[1:3]
        out(Port.SETPOINT_HL, 0, bytes((cmd,)) + b + bytes((ret & 0xFF,)))

    def _in_group(self, mask: int) -> bool:
        own = int(self.vehicle.params.get("hlCommander.groupmask"))
        return mask == 0 or (mask & own) != 0

    def _run(self, cmd: int, v: tuple) -> int:
        veh = self.vehicle
        if cmd == SET_GROUP_MASK:
            veh.params.set("hlCommander.groupmask", v[0])
            return 0
        if cmd == DEFINE_TRAJECTORY:
            traj_id, location, ttype, offset, n = v
            if location != 1:
                return EINVAL
            return veh.hl.define_trajectory(traj_id, ttype, offset, n)
        if not self._in_group(v[0]):
            return 0
        if cmd == STOP:
            return veh.hl_stop()
        if cmd in (TAKEOFF_2, LAND_2):
            _, height, yaw, use_current, duration = v
            return veh.hl_takeoff_land(cmd == TAKEOFF_2, height, None if use_current else yaw,
                                       duration, None, False)
        if cmd in (TAKEOFF_VEL, LAND_VEL):
            _, height, rel, yaw, use_current, vel = v
            return veh.hl_takeoff_land(cmd == TAKEOFF_VEL, height, None if use_current else yaw,
                                       0.0, vel, bool(rel))
        if cmd == GO_TO:
            _, rel, x, y, z, yaw, duration = v
            return veh.hl_go_to(x, y, z, yaw, duration, bool(rel))
        if cmd == GO_TO_2:
            _, rel, linear, x, y, z, yaw, duration = v
            return veh.hl_go_to(x, y, z, yaw, duration, bool(rel), bool(linear))
        if cmd == START_TRAJECTORY:
            _, rel, rev, traj_id, ts = v
            return veh.hl_start_trajectory(traj_id, ts, bool(rel), bool(rev))
        if cmd == START_TRAJECTORY_2:
            _, rel_pos, _rel_yaw, rev, traj_id, ts = v
            return veh.hl_start_trajectory(traj_id, ts, bool(rel_pos), bool(rev))
        return ENOEXEC  # SPIRAL is not emulated
