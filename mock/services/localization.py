"""Port 6, localization (fw ``crtp_localization_service.c``).

6:0 external position and 6:1 external pose feed the estimator (they are recorded and the
estimate is pulled toward them); 6:1 types 3/4 are the pre-protocol-12 emergency stop and its
watchdog; LH persist is answered with failure (no lighthouse deck); others are ignored.
"""
from __future__ import annotations

import math
import struct

from cfindi.mock.crtp import Port

RANGE_STREAM, LPP_SHORT, EMERGENCY_STOP, EMERGENCY_STOP_WDT, EXT_POSE, EXT_POSE_PACKED = (
    0, 2, 3, 4, 8, 9)
LH_PERSIST = 11


class LocalizationService:
    port = Port.LOCALIZATION

    def __init__(self, vehicle) -> None:
        self.vehicle = vehicle

    def handle(self, ch: int, data: bytes, out) -> None:
        if ch == 0 and len(data) == 12:
            xyz = struct.unpack("<fff", data)
            if all(math.isfinite(v) for v in xyz):
                self.vehicle.external_position(xyz, None)
        elif ch == 1 and data:
            t = data[0]
            if t == EMERGENCY_STOP and len(data) == 1:
                self.vehicle.supervisor.emergency_stop()
            elif t == EMERGENCY_STOP_WDT and len(data) == 1:
                self.vehicle.supervisor.kick_estop_watchdog(self.vehicle.now_ms())
            elif t == EXT_POSE and len(data) == 29:
                v = struct.unpack("<7f", data[1:])
                if all(math.isfinite(x) for x in v):
                    self.vehicle.external_position(v[:3], v[3:])
            elif t == LPP_SHORT and len(data) >= 2:
                out(Port.LOCALIZATION, 1, bytes((LPP_SHORT, data[1], 0)))
            elif t == LH_PERSIST and len(data) == 5:
                out(Port.LOCALIZATION, 1, bytes((LH_PERSIST, 0)))
        # 6:2 packed external positions address other Crazyflies by id: ignored (no id set)
