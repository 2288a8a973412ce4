"""In-process handle of one simulated Crazyflie (core + UDP server), and several at once."""
from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from cfindi.errors import ConfigError
from cfindi.mock.clock import SimClock
from cfindi.mock.core import Core
from cfindi.mock.faults import FaultConfig, Faults
from cfindi.mock.radio import SharedRadio
from cfindi.mock.server import MockServer
from cfindi.mock.vehicle import VehicleOptions
from cfindi.mock.world import World


class MockCrazyflie:
    """Start/stop one instance. ``port=0`` picks an ephemeral port; see :attr:`uri`.

    ``speed``: "realtime", "max", "stepped" (advance only via :meth:`advance`) or a factor.
    A "max" mock keeps its thread busy: a cflib client in the same process then gets the GIL
    only every switch interval (its connect measured 2-3 s instead of 0.25 s); run it in its
    own process (``python -m cfindi.mock``) or use "stepped" for fast in-process simulation.
    ``faults``: a :class:`FaultConfig` (changeable later via :meth:`set_faults`).
    ``persist``: JSON file of the persistent-param store (None = in memory).
    ``world``/``world_index``: a shared :class:`cfindi.mock.world.World` this vehicle reports its truth
    to (see :func:`start_many`). ``shared_radio``: the :class:`cfindi.mock.radio.SharedRadio`
    this vehicle's link shares with others (its link model is then the radio's).
    Extra keyword arguments go to :class:`VehicleOptions` (vehicle, seed, start, controller,
    noise, require_arming, battery_soc).
    """

    def __init__(self, port: int = 19850, host: str = "127.0.0.1", speed: str | float = "realtime",
                 faults: FaultConfig | None = None, persist: str | None = None,
                 autostart: bool = True, world: World | None = None, world_index: int = 0,
                 shared_radio: SharedRadio | None = None, **vehicle_options: Any) -> None:
        opts = VehicleOptions(**vehicle_options)
        self.core = Core(opts, persist)
        self.world = world
        if world is not None:
            self.core.vehicle.world, self.core.vehicle.world_index = world, world_index
            world.place(world_index, self.core.vehicle.x[0, 0:3])
        self.server = MockServer(self.core, host, port, SimClock(speed),
                                 Faults(faults, seed=opts.seed, shared_radio=shared_radio))
        if autostart:
            self.server.start()

    @property
    def uri(self) -> str:
        return self.server.uri

    @property
    def port(self) -> int:
        return self.server.port

    @property
    def vehicle(self):
        """The vehicle object: read it only through :meth:`read` while running."""
        return self.core.vehicle

    def start(self) -> MockCrazyflie:
        self.server.start()
        return self

    def stop(self) -> None:
        self.server.stop()

    def __enter__(self) -> MockCrazyflie:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def advance(self, seconds: float, timeout: float = 60.0) -> None:
        """Stepped clock: simulate ``seconds`` (UDP packets are served in between)."""
        self.server.advance(seconds, timeout)

    def read(self, fn: Callable[[Any], Any]) -> Any:
        """Run ``fn(vehicle)`` on the loop thread and return the result."""
        return self.server.call(lambda: fn(self.core.vehicle))

    def set_param(self, name: str, value: float, notify: bool = True) -> None:
        """Set a parameter on board; with ``notify`` the client is told (VALUE_UPDATED, as the
        firmware's paramSetInt/paramSetFloat), so cflib's ``param.values`` follow."""
        def _set() -> None:
            self.core.params.set(name, value)
            if notify:
                self.core.push_param(name)
        self.server.call(_set)

    def set_faults(self, **changes: float) -> None:
        self.server.call(lambda: self.server.faults.update(**changes))

    def go_silent(self, seconds: float) -> None:
        self.server.call(lambda: self.server.faults.go_silent(seconds))

    @property
    def sim_time(self) -> float:
        return self.server.call(lambda: self.server.clock.t)

    @property
    def errors(self) -> list[str]:
        """Handler exceptions caught by the server (a correct run has none)."""
        return list(self.server.errors)


def start_many(count: int, base_port: int = 19850, host: str = "127.0.0.1",
               spacing: float = 0.5, persist: str | None = None,
               starts: Sequence[Sequence[float]] | None = None, shared_world: bool = True,
               world: World | None = None, world_first: int = 0,
               usdlog: str | None = None, radio_budget: float | None = None,
               **kwargs: Any) -> list[MockCrazyflie]:
    """``count`` instances on consecutive ports (or ephemeral ones if base_port == 0), placed
    ``spacing`` m apart along x, or at ``starts`` (one firmware-world ENU position [m] per
    instance). With ``shared_world`` (default) they share one :class:`cfindi.mock.world.World`
    (``mocks[0].world``): each knows the others' true positions (``sim.nearest``,
    ``sim.minSep``); ``world``/``world_first``: join an existing (e.g. shared-memory) world as
    its vehicles ``world_first``.. instead. Seeds are ``seed + i``; with ``persist`` the
    persistent-param store of instance i is ``persist`` (one instance) or ``persist.i``;
    likewise the micro-SD log file ``usdlog``. ``radio_budget`` [packets/s]: all instances are
    Crazyflies on ONE Crazyradio that does that many exchanges per second in total
    (:class:`cfindi.mock.radio.SharedRadio`; each link uses the radio link model)."""
    seed = kwargs.pop("seed", 0)
    if starts is not None:
        pts = np.asarray(starts, dtype=float)
        if pts.shape != (count, 3) or not np.all(np.isfinite(pts)):
            raise ConfigError(f"starts: need {count} finite (x, y, z) positions, got {starts!r}")
        place = [tuple(float(v) for v in p) for p in pts]
    else:
        place = [(i * spacing, 0.0, 0.0) for i in range(count)]
    if world is None and shared_world:
        world, world_first = World(count), 0
    radio = None if radio_budget is None else SharedRadio(radio_budget)
    out: list[MockCrazyflie] = []
    try:
        for i in range(count):
            store = None if not persist else (persist if count == 1 else f"{persist}.{i}")
            usd = None if not usdlog else (usdlog if count == 1 else f"{usdlog}.{i}")
            out.append(MockCrazyflie(port=base_port + i if base_port else 0, host=host,
                                     seed=seed + i, start=place[i], persist=store,
                                     usdlog=usd, world=world, world_index=world_first + i,
                                     shared_radio=radio, **kwargs))
    except Exception:
        for m in out:
            m.stop()
        raise
    return out
