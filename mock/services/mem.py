"""Port 4, memory (fw ``mem.c``): the memory tester and the trajectory memory.

Ids in registration order as on board: ``memInit`` registers the memory tester first
(MEM_TYPE_TESTER, 0x1000 bytes: reads give ``address & 0xff``, writes are verified against the
same pattern and counted in ``memTst.errCntW``; writing ``memTst.resetW`` = 1 zeroes the count
at the next write), then the high-level commander registers its trajectory memory (4096 bytes).
Type codes are cflib's (``MemoryElement.TYPE_*``).
"""
from __future__ import annotations

import struct

from cflib.crazyflie.mem.memory_element import MemoryElement

from cfindi.mock.crtp import EIO, Port
from cfindi.mock.services import Reply

CH_INFO, CH_READ, CH_WRITE = 0, 1, 2
CMD_NBR, CMD_DETAILS = 1, 2
MEM_TYPE_TESTER = MemoryElement.TYPE_MEMORY_TESTER
MEM_TYPE_TRAJ = MemoryElement.TYPE_TRAJ
MEM_TESTER_SIZE = 0x1000  # fw mem.c MEM_TESTER_SIZE
TRAJECTORY_MEMORY_SIZE = 4096  # fw crtp_commander_high_level.c
MAX_READ = 24  # fw MEM_READ / cflib: at most 24 data bytes per read


class MemoryTester:
    """fw mem.c handleMemTesterRead/Write."""

    size = MEM_TESTER_SIZE
    mem_type = MEM_TYPE_TESTER

    def __init__(self) -> None:
        self.reset_requested = 0  #: memTst.resetW
        self.error_count = 0  #: memTst.errCntW
        self.on_reset = lambda: None  #: the param reads 0 again (fw clears the variable)

    def read(self, addr: int, n: int) -> bytes:
        return bytes((addr + i) & 0xFF for i in range(n))

    def write(self, addr: int, data: bytes) -> None:
        if self.reset_requested:
            self.reset_requested = 0
            self.error_count = 0
            self.on_reset()
        for i, b in enumerate(data):
            if b != (addr + i) & 0xFF:
                self.error_count += 1
                break


class TrajectoryMemory:
    """The high-level commander's trajectory memory (raw bytes)."""

    size = TRAJECTORY_MEMORY_SIZE
    mem_type = MEM_TYPE_TRAJ

    def __init__(self) -> None:
        self.data = bytearray(TRAJECTORY_MEMORY_SIZE)

    def read(self, addr: int, n: int) -> bytes:
        return bytes(self.data[addr:addr + n])

    def write(self, addr: int, data: bytes) -> None:
        self.data[addr:addr + len(data)] = data


class MemService:
    """Memory count/info, read and write of the memories above."""

    port = Port.MEM

    def __init__(self) -> None:
        self.tester = MemoryTester()
        self.traj = TrajectoryMemory()
        self.trajectory = self.traj.data  #: the bytes the HL commander reads
        self.memories = (self.tester, self.traj)

    def handle(self, ch: int, data: bytes, out: Reply) -> None:
        if not data:
            return
        mems = self.memories
        if ch == CH_INFO:
            if data[0] == CMD_NBR:
                out(Port.MEM, CH_INFO, bytes((CMD_NBR, len(mems))))
            elif data[0] == CMD_DETAILS and len(data) >= 2:
                mid = data[1]
                if mid < len(mems):
                    m = mems[mid]
                    out(Port.MEM, CH_INFO, struct.pack("<BBBI", CMD_DETAILS, mid, m.mem_type,
                                                       m.size) + bytes(8))
                else:  # fw: unknown id -> info with the id only
                    out(Port.MEM, CH_INFO, bytes((CMD_DETAILS, mid)))
        elif ch == CH_READ and len(data) >= 6:
            mid, addr, n = data[0], *struct.unpack_from("<IB", data, 1)
            head = struct.pack("<BI", mid, addr)
            if mid >= len(mems) or n > MAX_READ or addr + n > mems[mid].size:
                out(Port.MEM, CH_READ, head + bytes((EIO,)))
            else:
                out(Port.MEM, CH_READ, head + b"\0" + mems[mid].read(addr, n))
        elif ch == CH_WRITE and len(data) >= 5:
            mid, addr = data[0], struct.unpack_from("<I", data, 1)[0]
            payload = data[5:]
            head = struct.pack("<BI", mid, addr)
            if mid >= len(mems) or addr + len(payload) > mems[mid].size:
                out(Port.MEM, CH_WRITE, head + bytes((EIO,)))
            else:
                mems[mid].write(addr, payload)
                out(Port.MEM, CH_WRITE, head + b"\0")
