"""A burst of 5000 echo packets sent back to back by cflib's UDP driver all come back.

Over the radio none would be lost (the Crazyradio's send queue blocks the sender). Measured
before the mock's receiver thread and large buffers: 36 % (58-82 % in the issue's runs).
"""
from __future__ import annotations

import struct

import cflib.crtp
from cflib.crtp.crtpstack import CRTPPacket

from cfindi.link.backend import init_drivers
from cfindi.link.cflib_compat import UDP_RCVBUF_BYTES as RCVBUF_BYTES
from cfindi.link.cflib_compat import receive_buffer_bytes
from cfindi.mock.process import MockProcess

N = 5000


def test_5000_back_to_back_echoes_all_return_in_order():
    init_drivers()  # the ground station's UDP receive-buffer patch is part of the fix
    with MockProcess(controller=0, seed=3, timeout=60.0) as proc:
        link = cflib.crtp.get_link_driver(proc.uri)
        try:
            assert receive_buffer_bytes(link) >= min(RCVBUF_BYTES, 1 << 20)
            for i in range(N):
                pk = CRTPPacket()
                pk.set_header(15, 0)
                pk.data = struct.pack("<I", i)
                link.send_packet(pk)
            got = []
            while len(got) < N:
                pk = link.receive_packet(10.0)  # deadline per packet, not a sleep
                if pk is None:
                    break
                if pk.port == 15 and pk.channel == 0:
                    got.append(struct.unpack("<I", pk.data[:4])[0])
        finally:
            link.close()
    assert len(got) == N, f"{len(got)} of {N} came back"
    assert got == list(range(N))
