"""Port 9, supervisor (fw ``crtp_supervisor.c``): state queries (9:0) and commands (9:1)."""
from __future__ import annotations

import struct

from cfindi.mock.crtp import Port

GET_STATE_BITFIELD = 0x0C
CMD_ARM, CMD_RECOVER, CMD_EMERGENCY_STOP, CMD_ESTOP_WDT = 1, 2, 3, 4


class SupervisorService:
    port = Port.SUPERVISOR

    def __init__(self, vehicle) -> None:
        self.vehicle = vehicle

    def handle(self, ch: int, data: bytes, out) -> None:
        if not data:
            return
        sup, cmd = self.vehicle.supervisor, data[0]
        if ch == 0:
            bits = self.vehicle.supervisor_bitfield()
            if cmd == GET_STATE_BITFIELD:
                out(Port.SUPERVISOR, 0, struct.pack("<BH", 0x80 | cmd, bits))
            elif 1 <= cmd <= 11:
                out(Port.SUPERVISOR, 0, bytes((0x80 | cmd, (bits >> (cmd - 1)) & 1)))
        elif ch == 1:
            if cmd == CMD_ARM and len(data) >= 2:
                ok = sup.request_arm(bool(data[1]))
                out(Port.SUPERVISOR, 1, bytes((0x80 | cmd, int(ok), int(sup.is_armed))))
            elif cmd == CMD_RECOVER:
                ok = sup.request_recover()
                out(Port.SUPERVISOR, 1, bytes((0x80 | cmd, int(ok), int(not sup.is_crashed))))
            elif cmd == CMD_EMERGENCY_STOP:
                sup.emergency_stop()
            elif cmd == CMD_ESTOP_WDT:
                sup.kick_estop_watchdog(self.vehicle.now_ms())
