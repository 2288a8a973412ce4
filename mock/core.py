"""The simulated Crazyflie behind one UDP port: TOCs, params, log blocks, services, vehicle.

:class:`Core` is transport-free (the :class:`cfindi.mock.server.MockServer` feeds it packets and calls
:meth:`Core.step` at 1 kHz), so the packet handlers can be fuzzed without sockets.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

from cfindi.fw import toc as fwtoc
from cfindi.fw.params import ParamStore, Policy
from cfindi.mock import crtp
from cfindi.mock.ctrl_adapters import warm_kernels
from cfindi.mock.logblocks import LogBlocks
from cfindi.mock.params import Eeprom
from cfindi.mock.services.commander import CommanderService
from cfindi.mock.services.console import ConsoleService
from cfindi.mock.services.hl_commander import HighLevelService
from cfindi.mock.services.link import LinkService
from cfindi.mock.services.localization import LocalizationService
from cfindi.mock.services.log import LogService
from cfindi.mock.services.mem import MemService
from cfindi.mock.services.param import ParamService
from cfindi.mock.services.platform import PlatformService
from cfindi.mock.services.supervisor import SupervisorService
from cfindi.mock.toc import LogToc, ParamToc
from cfindi.mock.vehicle import Vehicle, VehicleOptions


class Core:
    """Everything a Crazyflie answers; ``attach(server)`` gives it the clock and the link."""

    def __init__(self, options: VehicleOptions | None = None,
                 persist_path: str | None = None) -> None:
        self.options = options or VehicleOptions()
        self.log_toc = LogToc()
        self.params = ParamStore(policy=Policy.FIRMWARE)  #: the one parameter store
        self.param_toc = ParamToc(self.params)
        self.server: Any = None
        self._now_ms: Callable[[], float] = lambda: 0.0
        self.console = ConsoleService(self._send)
        self.vehicle = Vehicle(self.options, now_ms=lambda: self._now_ms(),
                               console=self.console.write)
        self.mem = MemService()
        own = {"memTst.errCntW": lambda: self.mem.tester.error_count}
        # TOC order: the firmware's general groups, the INDI groups, then the vehicle's extras
        for spec in fwtoc.LOG_VARS:
            self.log_toc.add(spec.name, spec.ctype,
                             own.get(spec.name) or self.vehicle.getter(spec.name))
        for name, ctype, getter in self.vehicle.extra_log_vars():
            self.log_toc.add(name, ctype, getter)
        for spec in (*fwtoc.PARAMS, *self.vehicle.extra_params()):
            self.params.add_spec(spec)
        self.eeprom = Eeprom(self.params, persist_path)
        self.params.on_change("memTst.resetW",
                              lambda e: setattr(self.mem.tester, "reset_requested", int(e.value)))
        self.mem.tester.on_reset = lambda: setattr(self.params.entry("memTst.resetW"), "value", 0)
        self.logs = LogBlocks(self.log_toc)
        self.vehicle.bind_params(self.params)
        self.eeprom.apply_stored()
        self.vehicle.step()  # warm-up: load/compile the numba kernels before the first client
        warm_kernels(self.vehicle)  # ... of the controller that is not active too
        self.vehicle.reboot()
        self.vehicle.memory = self.mem.trajectory
        services = [
            LinkService(lambda: self.params.get("crtpsrv.echoDelay")),
            PlatformService(self.vehicle.supervisor),
            LogService(self.logs, lambda: self._now_ms()),
            ParamService(self.params, self.eeprom, self.param_toc), self.mem,
            CommanderService(self.vehicle), HighLevelService(self.vehicle),
            LocalizationService(self.vehicle), SupervisorService(self.vehicle), self.console,
        ]
        self.services: dict[int, Any] = {}
        for s in services:
            for port in getattr(s, "ports", (s.port,)):
                self.services[int(port)] = s

    def attach(self, server: Any) -> None:
        self.server = server
        self._now_ms = lambda: server.clock.ms
        self.vehicle.faults = server.faults
        self.vehicle.server = server
        self.vehicle.push_param = self.push_param

    def push_param(self, name: str) -> None:
        """Tell the client a param changed on board (misc VALUE_UPDATED ``[01, id, value]``),
        as the firmware's paramSetInt/paramSetFloat do."""
        e = self.params.entry(name)
        self._send(crtp.Port.PARAM, 3, bytes((1, e.ident & 0xFF, e.ident >> 8)) + e.pack())

    def _send(self, port: int, ch: int, payload: bytes) -> None:
        if self.server is not None:
            self.server.send_to_client(port, ch, payload)

    # -- called by the server loop ----------------------------------------------------------
    def dispatch(self, pkt: crtp.Packet, out: Callable[[int, int, bytes], None]) -> None:
        """Route one decoded packet; unknown ports are ignored as by the firmware."""
        svc = self.services.get(pkt.port)
        if svc is None:
            return
        try:
            if hasattr(svc, "handle_port"):
                svc.handle_port(pkt.port, pkt.channel, pkt.data, out)
            else:
                svc.handle(pkt.channel, pkt.data, out)
        finally:
            v = self.vehicle
            if v.link_actions:  # e.g. sim.silentMs: start only after the write was echoed
                todo, v.link_actions = v.link_actions, []
                for fn in todo:
                    fn()

    def step(self) -> None:
        self.vehicle.step()

    def client_lost(self) -> None:
        """~1 s of silence: stop and delete every log block (fw resets logging)."""
        self.logs.reset()
