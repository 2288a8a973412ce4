"""Supervisor state machine (fw ``supervisor.c``, ``supervisor_state_machine.c``, CF2.x defaults).

Auto-arming (``CONFIG_MOTORS_REQUIRE_ARMING=n``) unless ``require_arming``; states and timeouts
as firmware-indi.md §3.4/3.5: setpoint watchdog 500 ms -> level-out, 2000 ms -> free fall ->
locked (reboot needed); tumble (acc.z < 0.5 g for 1 s or < -0.2 g for 0.1 s) -> crashed
(recover command needed); emergency stop (command, ``stabilizer.stop``, or an emergency-stop
watchdog that expired 1 s after its last kick) -> locked. Evaluated every step (1 kHz); timers in
sim milliseconds.
"""
from __future__ import annotations

from enum import IntEnum

WDT_STABILIZE_MS = 500.0
WDT_SHUTDOWN_MS = 2000.0
ESTOP_WDT_MS = 1000.0
LANDED_NO_THRUST_MS = 2000.0
TUMBLE_LOW_G, TUMBLE_LOW_MS = 0.5, 1000.0
TUMBLE_NEG_G, TUMBLE_NEG_MS = -0.2, 100.0


class State(IntEnum):
    PRE_FLIGHT_NOT_PASSED = 0
    PRE_FLIGHT_PASSED = 1
    READY_TO_FLY = 2
    FLYING = 3
    LANDED = 4
    RESET = 5
    WARNING_LEVEL_OUT = 6
    EXCEPT_FREE_FALL = 7
    LOCKED = 8
    EXCEPT_NOT_MOVING = 9
    CRASHED = 10


# cflib supervisor.py BIT_* positions
BIT_CAN_BE_ARMED, BIT_IS_ARMED, BIT_AUTO_ARMED, BIT_CAN_FLY, BIT_IS_FLYING = 0, 1, 2, 3, 4
BIT_TUMBLED, BIT_LOCKED, BIT_CRASHED, BIT_HL_ACTIVE, BIT_HL_FINISHED, BIT_HL_DISABLED = range(5, 11)

_MOTORS_ALLOWED = {State.READY_TO_FLY, State.FLYING, State.WARNING_LEVEL_OUT, State.LANDED}


class Supervisor:
    """State, arming and the checks; :meth:`update` says what the stabilizer may do."""

    def __init__(self, require_arming: bool = False) -> None:
        self.require_arming = require_arming
        self.console = None  # callable(str)
        self.reset()

    def reset(self) -> None:
        self.state = State.PRE_FLIGHT_NOT_PASSED
        self.armed = not self.require_arming
        self.estop = False
        self.estop_wdt_kicked_ms: float | None = None
        self.tumbled = False
        self._low_g_ms = 0.0
        self._neg_g_ms = 0.0
        self._no_thrust_ms = 0.0
        self._landed_ms = 0.0
        self.is_flying = False
        self.tumble_check = True
        self.landed_timeout_ms = 3000.0

    # -- commands ---------------------------------------------------------------------------
    def request_arm(self, arm: bool) -> bool:
        if self.state in (State.LOCKED, State.CRASHED, State.EXCEPT_FREE_FALL):
            return False
        if arm and not self.can_be_armed:
            return False
        self.armed = arm
        return True

    def request_recover(self) -> bool:
        if self.state != State.CRASHED or self.tumbled:
            return False
        self._goto(State.PRE_FLIGHT_NOT_PASSED)
        return True

    def emergency_stop(self) -> None:
        self.estop = True

    def kick_estop_watchdog(self, now_ms: float) -> None:
        self.estop_wdt_kicked_ms = now_ms

    # -- properties -------------------------------------------------------------------------
    @property
    def is_armed(self) -> bool:
        return self.armed

    @property
    def is_crashed(self) -> bool:
        return self.state == State.CRASHED

    @property
    def is_locked(self) -> bool:
        return self.state == State.LOCKED

    @property
    def can_be_armed(self) -> bool:
        return self.state in (State.PRE_FLIGHT_PASSED, State.READY_TO_FLY) or (
            self.state == State.PRE_FLIGHT_NOT_PASSED and not self.tumbled)

    @property
    def can_fly(self) -> bool:
        return self.state in _MOTORS_ALLOWED and self.armed

    def bitfield(self, hl_active: bool, hl_finished: bool, hl_disabled: bool) -> int:
        bits = (self.can_be_armed, self.is_armed, self.armed and not self.require_arming,
                self.can_fly, self.is_flying, self.tumbled, self.is_locked, self.is_crashed,
                hl_active, hl_finished, hl_disabled)
        return sum(1 << i for i, b in enumerate(bits) if b)

    def _goto(self, s: State) -> None:
        if s != self.state:
            self.state = s
            if self.console is not None:
                self.console(f"SUPERVISOR: {s.name}\n")

    # -- per-step update --------------------------------------------------------------------
    def update(self, dt_ms: float, acc_z_g: float, motors_above_idle: bool,
               setpoint_age_ms: float, setpoint_is_null: bool, now_ms: float) -> str:
        """Advance the state machine; returns 'run', 'level' (level-out), or 'off' (null setpoint)."""
        self._tumble(dt_ms, acc_z_g)
        if self.estop_wdt_kicked_ms is not None and now_ms - self.estop_wdt_kicked_ms > ESTOP_WDT_MS:
            self.estop = True
        self._flying(dt_ms, motors_above_idle)
        s = self.state
        if self.estop and s != State.LOCKED:
            self._goto(State.EXCEPT_FREE_FALL)
            self._goto(State.LOCKED)
            return "off"
        if s == State.LOCKED:
            return "off"
        if self.tumbled and self.tumble_check and s != State.CRASHED:
            self._goto(State.CRASHED)
            return "off"
        if s == State.CRASHED:
            return "off"
        if s == State.PRE_FLIGHT_NOT_PASSED:
            if not self.tumbled:
                self._goto(State.PRE_FLIGHT_PASSED)
        if self.state == State.PRE_FLIGHT_PASSED:
            if self.armed:
                self._goto(State.READY_TO_FLY)
            else:
                return "off"
        s = self.state
        if not self.armed:
            self._goto(State.PRE_FLIGHT_PASSED)
            return "off"
        if s == State.READY_TO_FLY:
            if self.is_flying:
                self._goto(State.FLYING)
        elif s in (State.FLYING, State.WARNING_LEVEL_OUT):
            if setpoint_age_ms > WDT_SHUTDOWN_MS:
                self._goto(State.EXCEPT_FREE_FALL)
                self._goto(State.LOCKED)
                return "off"
            if not self.is_flying:
                self._goto(State.LANDED)
                self._landed_ms = 0.0
            elif setpoint_age_ms > WDT_STABILIZE_MS:
                self._goto(State.WARNING_LEVEL_OUT)
                return "level"
            else:
                self._goto(State.FLYING)
        elif s == State.LANDED:
            if self.is_flying:
                self._goto(State.FLYING)
            else:
                self._landed_ms += dt_ms
                if self._landed_ms > self.landed_timeout_ms:
                    self._goto(State.RESET)
                    self._goto(State.PRE_FLIGHT_NOT_PASSED)
                    self.armed = not self.require_arming
        return "run" if self.can_fly else "off"

    def _tumble(self, dt_ms: float, acc_z_g: float) -> None:
        self._low_g_ms = self._low_g_ms + dt_ms if acc_z_g < TUMBLE_LOW_G else 0.0
        self._neg_g_ms = self._neg_g_ms + dt_ms if acc_z_g < TUMBLE_NEG_G else 0.0
        self.tumbled = self.tumble_check and (self._low_g_ms > TUMBLE_LOW_MS
                                              or self._neg_g_ms > TUMBLE_NEG_MS)

    def _flying(self, dt_ms: float, motors_above_idle: bool) -> None:
        if motors_above_idle:
            self._no_thrust_ms = 0.0
            self.is_flying = True
        else:
            self._no_thrust_ms += dt_ms
            if self._no_thrust_ms > LANDED_NO_THRUST_MS:
                self.is_flying = False
