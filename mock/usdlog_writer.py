"""µSD-deck recording of a mock flight (issue 11): the hook between the mock and
:mod:`cfindi.logs.usdwriter`.

Enabled by ``VehicleOptions.usdlog`` (a file path; ``usdlog_preset`` picks the variable list,
default "brushed-cf21-rpm"). Mode 1: a record every ``1000/frequency`` stabilizer steps of the
1 kHz loop, with the firmware timestamp [µs]; dropped-record runs per the preset's drop model;
``config.txt`` written next to the log. The CRC trailer is written by :meth:`close` (also at
interpreter exit); a mock killed before leaves a truncated file, as a deck losing power does.
"""
from __future__ import annotations

import atexit
from dataclasses import replace
from pathlib import Path

from cfindi import frames
from cfindi.fw import ident_names as FN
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
        self.writer = UsdStreamWriter(self.path, {self.cfg.event: self.cfg.variables})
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

    def tick(self) -> None:
        """Call once per 1 kHz step (after the controller ran)."""
        if self.writer.closed or self.v.k % self.every:
            return
        if self.drops.drop():
            return
        self.writer.record(self.cfg.event, int(round(self.v.now_ms() * 1000.0)),
                           [g() for g in self.getters])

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
    def params() -> list[tuple]:
        """The deck's params (name, type, default, read-only, persistent) for the TOC."""
        return [(FN.USD_CAN_LOG, "uint8_t", 1, True, False),
                (FN.USD_LOGGING, "uint8_t", 0, False, False)]

    def bind(self, store) -> None:
        """deck.bcUSD = 1; ``usd.logging`` writes start/stop (on the server loop thread, as
        the steps: the file is closed before the write is acknowledged)."""
        store.toc.by_name[FN.USD_DECK].value = 1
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
