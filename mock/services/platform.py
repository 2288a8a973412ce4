"""Port 13, platform (fw ``platformservice.c``): version, legacy arm/recover, app channel."""
from __future__ import annotations

import struct

from cfindi.fw.toc import CRTP_PROTOCOL_VERSION, DEVICE_TYPE_NAME, FIRMWARE_TAG
from cfindi.mock.crtp import Port
from cfindi.mock.services import Reply

CH_COMMAND, CH_VERSION, CH_APP = 0, 1, 2


class PlatformService:
    """13:1 version (protocol 12, firmware tag, device type); 13:0 legacy commands."""

    port = Port.PLATFORM

    def __init__(self, supervisor) -> None:
        self.sup = supervisor

    def handle(self, ch: int, data: bytes, out: Reply) -> None:
        if not data:
            return
        cmd = data[0]
        if ch == CH_VERSION:
            if cmd == 0:
                out(Port.PLATFORM, CH_VERSION, struct.pack("<Bi", 0, CRTP_PROTOCOL_VERSION))
            elif cmd == 1:
                out(Port.PLATFORM, CH_VERSION, b"\x01" + FIRMWARE_TAG.encode()[:29])
            elif cmd == 2:
                out(Port.PLATFORM, CH_VERSION, b"\x02" + DEVICE_TYPE_NAME.encode()[:29])
        elif ch == CH_COMMAND:
            if cmd == 0 and len(data) >= 2:  # continuous wave: not emulated, echoed
                out(Port.PLATFORM, CH_COMMAND, data[:2])
            elif cmd == 1 and len(data) >= 2:  # legacy arming
                ok = self.sup.request_arm(bool(data[1]))
                out(Port.PLATFORM, CH_COMMAND, bytes((1, int(ok), int(self.sup.is_armed))))
            elif cmd == 2:  # legacy crash recovery
                ok = self.sup.request_recover()
                out(Port.PLATFORM, CH_COMMAND, bytes((2, int(ok), int(not self.sup.is_crashed))))
            elif cmd == 3:  # user notification: fw answers with an empty payload
                out(Port.PLATFORM, CH_COMMAND, b"")
        # CH_APP: no app is loaded; packets are dropped as by a firmware without app.
