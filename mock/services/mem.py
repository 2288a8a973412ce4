"""Port 4, memory (fw ``crtp_mem.c``): one trajectory memory (type 0x12, 4096 bytes)."""
from __future__ import annotations

import struct

from mock.crtp import EIO, Port
from mock.services import Reply

CH_INFO, CH_READ, CH_WRITE = 0, 1, 2
MEM_TYPE_TRAJ = 0x12
TRAJECTORY_MEMORY_SIZE = 4096  # fw crtp_commander_high_level.c


class MemService:
    """Memory count/info, and read/write of the trajectory memory used by the HL commander."""

    port = Port.MEM

    def __init__(self) -> None:
        self.trajectory = bytearray(TRAJECTORY_MEMORY_SIZE)

    def handle(self, ch: int, data: bytes, out: Reply) -> None:
        if not data:
            return
        if ch == CH_INFO:
            if data[0] == 1:
                out(Port.MEM, CH_INFO, bytes((1, 1)))
            elif data[0] == 2 and len(data) >= 2:
                if data[1] == 0:
                    out(Port.MEM, CH_INFO, struct.pack("<BBBI", 2, 0, MEM_TYPE_TRAJ,
                                                       TRAJECTORY_MEMORY_SIZE) + bytes(8))
                else:  # fw: unknown id -> info with the id only
                    out(Port.MEM, CH_INFO, bytes((2, data[1])))
        elif ch == CH_READ and len(data) >= 6:
            mid, addr, n = data[0], *struct.unpack_from("<IB", data, 1)
            head = struct.pack("<BI", mid, addr)
            if mid != 0 or n > 24 or addr + n > TRAJECTORY_MEMORY_SIZE:
                out(Port.MEM, CH_READ, head + bytes((EIO,)))
            else:
                out(Port.MEM, CH_READ, head + b"\0" + bytes(self.trajectory[addr:addr + n]))
        elif ch == CH_WRITE and len(data) >= 5:
            mid, addr = data[0], struct.unpack_from("<I", data, 1)[0]
            payload = data[5:]
            head = struct.pack("<BI", mid, addr)
            if mid != 0 or addr + len(payload) > TRAJECTORY_MEMORY_SIZE:
                out(Port.MEM, CH_WRITE, head + bytes((EIO,)))
            else:
                self.trajectory[addr:addr + len(payload)] = payload
                out(Port.MEM, CH_WRITE, head + b"\0")
