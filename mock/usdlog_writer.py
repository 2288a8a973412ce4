"""µSD-deck recording of a mock flight: the hook between the mock and
:mod:`cfindi.logs.usdwriter`.

Enabled by ``VehicleOptions.usdlog`` (a file path; ``usdlog_preset`` picks the variable list,
default "brushed-cf21-rpm"). Mode 1: a record every ``1000/frequency`` stabilizer steps of the
1 kHz loop, with the firmware timestamp [µs]; dropped-record runs per the preset's drop model;
``config.txt`` written next to the log. Event triggers of the preset: ``estPose`` (the
firmware fires it on every external pose packet, 6:1 EXT_POSE) is recorded with the
``locSrv.*`` values of that packet at its arrival time, as it arrives (asynchronously, at the
motion-capture rate); lost like any record while a dropped-record run lasts. The CRC trailer
is written by :meth:`close` (also at interpreter exit); a mock killed before leaves a
truncated file, as a deck losing power does.
"""
from __future__ import annotations

import atexit
from dataclasses import replace
from pathlib import Path

from cfindi import frames
from cfindi.fw import ident_names as FN
from cfindi.fw.names import ParamSpec
from cfindi.logs.usdwriter import PRESETS, DropModel, UsdStreamWriter


class MockUsdRecorder:
    """Samples the vehicle's log variables and writes them as the deck would."""

    def __init__(self, vehicle, path: str, preset: str = "brushed-cf21-rpm") -> None:
        if preset not in PRESETS:
            from cfindi.errors import ConfigError

            raise ConfigError(f"unknown micro-SD preset {preset!r}: {sorted(PRESETS)}")
        self.cfg = replace(PRESETS[preset], seed=vehicle.opt.seed).validate()
        self.v = vehicle
        self.path = Path(path)
        self.path.with_name("config.txt").write_text(self.cfg.config_txt())
        self.getters = [self._getter(n) for n in self.cfg.variables]
        # tick outputs (PWM, controller) are read in the recording step; the plant and sensor
        # state one step earlier, i.e. the state that step started from and the firmware's log
        # would hold (tick() runs after the plant step: its rotor speeds have already seen the
        # new PWM for 1 ms, which the PWM -> RPM fit read as a 1 ms shorter lag)
        self.is_output = [n.split(".", 1)[0] in FN.TICK_OUTPUT_GROUPS for n in self.cfg.variables]
        self._state: list[float] | None = None
        self.writer = UsdStreamWriter(self.path, self.cfg.events)
        self.pose_vars = dict(self.cfg.triggers).get(FN.USD_POSE_EVENT)
        self._last_pose, self._last_pose_us = None, -1
        self.drops = DropModel(self.cfg.drops_per_min, self.cfg.drop_run, self.cfg.frequency_hz,
                               self.cfg.seed)
        self.every = max(1, int(round(1000.0 / self.cfg.frequency_hz)))
        atexit.register(self.close)

    def _getter(self, name: str):
        v = self.v
        if name in FN.PWM:
            i = FN.PWM.index(name)
            return lambda: v.pwm[i]
        if name in FN.RPM:
            i = FN.RPM.index(name)
            return lambda: float(frames.rad_s_to_rpm(v.x[0, 13 + i]))
        return v.getter(name)

    def _pose_event(self) -> None:
        """An ``estPose`` record for a new external pose packet (position + quaternion)."""
        ext = self.v.extpos
        if ext is self._last_pose or ext is None or ext[1] is None:
            return
        self._last_pose = ext
        if self.drops.dropping:
            return
        vals = dict(zip(FN.LOC_SRV, tuple(ext[0]) + tuple(ext[1])))
        t_us = max(int(round(ext[2] * 1000.0)), self._last_pose_us + 1)   # µs stamps increase
        self._last_pose_us = t_us
        self.writer.record(FN.USD_POSE_EVENT, t_us, [vals[n] for n in self.pose_vars])

    def _sample_state(self) -> list[float]:
        return [0.0 if o else g() for g, o in zip(self.getters, self.is_output)]

    def tick(self) -> None:
        """Call once per 1 kHz step, after the plant step (the state is then the next step's
        start state: sampled here one step before a recording step)."""
        if self.writer.closed:
            return
        if self.pose_vars:
            self._pose_event()
        if (self.v.k + 1) % self.every == 0:
            self._state = self._sample_state()
        if self.v.k % self.every:
            return
        state, self._state = self._state, None
        if self.drops.drop():
            return
        if state is None:               # the first step (no earlier one): the current state
            state = self._sample_state()
        row = [g() if o else s for g, o, s in zip(self.getters, self.is_output, state)]
        self.writer.record(self.cfg.event, int(round(self.v.now_ms() * 1000.0)), row)

    def close(self) -> None:
        self.writer.close()


class MockUsdDeck:
    """A µSD deck with its card as a folder (firmware ``usddeck.c`` behaviour as its params
    document it): ``usd.logging`` 1 starts logging into a new file ``logNN`` (NN the next free
    number, 00..99), 0 stops and closes it (CRC trailer written). ``config.txt`` is on the card."""

    def __init__(self, vehicle, folder: str, preset: str = "brushed-cf21-rpm") -> None:
        self.v = vehicle
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.preset = preset
        self.rec: MockUsdRecorder | None = None
        self.files: list[Path] = []

    @staticmethod
    def params() -> tuple[ParamSpec, ...]:
        """The deck's params for the TOC (usddeck.c ``PARAM_GROUP_START(usd)``)."""
        src = "crazyflie-firmware src/deck/drivers/src/usddeck.c"
        return (ParamSpec(FN.USD_CAN_LOG, "uint8_t", 1, readonly=True, source=src),
                ParamSpec(FN.USD_LOGGING, "uint8_t", 0, source=src))

    def bind(self, store) -> None:
        """deck.bcUSD = 1; ``usd.logging`` writes start/stop (on the server loop thread, as
        the steps: the file is closed before the write is acknowledged)."""
        store.entry(FN.USD_DECK).value = 1
        store.on_change(FN.USD_LOGGING, lambda e: self.enable(bool(e.value)))

    def _next_name(self) -> Path:
        for n in range(100):
            p = self.folder / f"log{n:02d}"
            if not p.exists():
                return p
        from cfindi.errors import ConfigError

        raise ConfigError(f"{self.folder}: the card holds 100 logs already (log00..log99)")

    def enable(self, on: bool) -> None:
        """Start (new file) or stop (close) logging; repeated values change nothing."""
        if on and self.rec is None:
            path = self._next_name()
            self.rec = MockUsdRecorder(self.v, str(path), self.preset)
            self.files.append(path)
        elif not on and self.rec is not None:
            self.rec.close()
            self.rec = None

    def tick(self) -> None:
        if self.rec is not None:
            self.rec.tick()
