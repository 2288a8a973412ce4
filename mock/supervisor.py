"""Supervisor state machine (fw ``supervisor.c``, ``supervisor_state_machine.c``, CF2.x defaults).

Auto-arming (``CONFIG_MOTORS_REQUIRE_ARMING=n``) unless ``require_arming``. The transition table
follows fw supervisor_state_machine.c (read at bitcraze/crazyflie-firmware 0cac4a31 / 0714e40f):
setpoint watchdog 500 ms -> WarningLevelOut, 2000 ms -> ExceptFreeFall -> Locked (reboot
needed); disarming or an emergency stop (command, ``stabilizer.stop``, or an emergency-stop
watchdog not kicked for 1 s) while flying -> Locked; tumble (acc.z < 0.5 g for 1 s or < -0.2 g
for 0.1 s, reset by free fall) -> Crashed (recover command needed); leaving the flying states
disarms. Evaluated at 25 Hz (fw RATE_SUPERVISOR); timers in sim milliseconds.
"""
from __future__ import annotations

from enum import IntEnum

from cfindi.mock.setpoint import ABS, DISABLE, VELOCITY, Setpoint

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
        self._now_ms: float = getattr(self, "_now_ms", 0.0)  #: vehicle time [ms], last update
        self.since_ms = self._now_ms  #: vehicle time [ms] at which ``state`` was entered
        self.armed = not self.require_arming
        self.estop = False
        self.estop_wdt_kicked_ms: float | None = None
        self.tumbled = False
        self._tilt_ms = 0.0
        self._no_thrust_ms = 0.0
        self._ever_thrust = False
        self._landed_ms = 0.0
        self._ready_ms = 0.0
        self.is_flying = False
        self.tumble_check = True
        self.landed_timeout_ms = 3000.0
        self.preflight_timeout_ms = 30000.0

    # -- commands ---------------------------------------------------------------------------
    def request_arm(self, arm: bool) -> bool:
        """fw supervisorRequestArming: arming needs state PreFlChecksPassed."""
        if arm == self.armed:
            return True
        if arm and not self.can_be_armed:
            return False
        self.armed = arm
        return True

    def request_recover(self) -> bool:
        """fw supervisorRequestCrashRecovery(true)."""
        if self.state != State.CRASHED:
            return True
        if self.tumbled:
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
        return self.state == State.PRE_FLIGHT_PASSED

    @property
    def can_fly(self) -> bool:
        """fw supervisorAreMotorsAllowedToRun."""
        return self.state in _MOTORS_ALLOWED

    @property
    def flying_state(self) -> bool:
        """fw isFlying log/bit: state Flying or WarningLevelOut."""
        return self.state in (State.FLYING, State.WARNING_LEVEL_OUT)

    def bitfield(self, hl_active: bool, hl_finished: bool, hl_disabled: bool) -> int:
        bits = (self.can_be_armed, self.is_armed, not self.require_arming, self.can_fly,
                self.flying_state, self.tumbled and self.tumble_check, self.is_locked,
                self.is_crashed, hl_active, hl_finished, hl_disabled)
        return sum(1 << i for i, b in enumerate(bits) if b)

    # -- update (25 Hz) ---------------------------------------------------------------------
    def update(self, dt_ms: float, acc_g: tuple[float, float, float], motors_above_idle: bool,
               setpoint_age_ms: float, setpoint_is_null: bool, now_ms: float) -> str:
        """Conditions -> transition table of fw supervisor_state_machine.c (+ Crashed, landed
        and preflight timeouts); returns 'run', 'level' (level-out) or 'off' (null setpoint)."""
        self._now_ms = now_ms
        self._tumble(dt_ms, acc_g)
        kicked = self.estop_wdt_kicked_ms
        if kicked is not None and now_ms - kicked > ESTOP_WDT_MS:
            self.estop = True
        self._flying(dt_ms, motors_above_idle)
        tumbled = self.tumbled and self.tumble_check
        warn, timeout = setpoint_age_ms > WDT_STABILIZE_MS, setpoint_age_ms > WDT_SHUTDOWN_MS
        s = self.state
        S = State
        if s == S.PRE_FLIGHT_NOT_PASSED:
            if self.estop:
                self._goto(S.EXCEPT_FREE_FALL)
            elif not tumbled:
                self._goto(S.PRE_FLIGHT_PASSED)
        elif s == S.PRE_FLIGHT_PASSED:
            if self.estop:
                self._goto(S.EXCEPT_FREE_FALL)
            elif tumbled:
                self._goto(S.PRE_FLIGHT_NOT_PASSED)
            elif self.armed:
                self._goto(S.READY_TO_FLY)
        elif s == S.READY_TO_FLY:
            self._ready_ms += dt_ms
            if self.estop:
                self._goto(S.EXCEPT_FREE_FALL)
            elif tumbled or not self.armed or self._ready_ms > self.preflight_timeout_ms:
                self._goto(S.PRE_FLIGHT_NOT_PASSED)
            elif self.is_flying:
                self._goto(S.FLYING)
        elif s in (S.FLYING, S.WARNING_LEVEL_OUT):
            if tumbled:
                self._goto(S.CRASHED)
            elif timeout or self.estop or not self.armed:
                self._goto(S.EXCEPT_FREE_FALL)
            elif s == S.FLYING and warn:
                self._goto(S.WARNING_LEVEL_OUT)
            elif s == S.WARNING_LEVEL_OUT and not warn:
                self._goto(S.FLYING)
            elif s == S.FLYING and not self.is_flying:
                self._goto(S.LANDED)
        elif s == S.LANDED:
            self._landed_ms += dt_ms
            if self.estop:
                self._goto(S.EXCEPT_FREE_FALL)
            elif self.is_flying:
                self._goto(S.FLYING)
            elif self._landed_ms > self.landed_timeout_ms:
                self._goto(S.RESET)
        elif s == S.RESET:
            self._goto(S.PRE_FLIGHT_NOT_PASSED)
        if self.state == S.EXCEPT_FREE_FALL:
            self._goto(S.LOCKED)
        if self.state == S.WARNING_LEVEL_OUT:
            return "level"
        return "run" if self.can_fly else "off"

    def _goto(self, s: State) -> None:
        if s == self.state:
            return
        self.state = s
        self.since_ms = self._now_ms
        if s == State.READY_TO_FLY:
            self._ready_ms = 0.0
        if s == State.LANDED:
            self._landed_ms = 0.0
        if s not in _MOTORS_ALLOWED:
            self.armed = False  # fw postTransitionActions: disarm outside the flying states
        if s == State.PRE_FLIGHT_PASSED and not self.require_arming:
            self.armed = True  # auto-arming
        if self.console is not None:
            self.console(f"SUP: {s.name}\n")

    def _tumble(self, dt_ms: float, acc: tuple[float, float, float]) -> None:
        """fw isTumbledCheck: tilted (acc.z < 0.5 g) > 1 s or upside down (< -0.2 g) > 0.1 s;
        free fall (|acc| < 0.1 g on every axis) is a valid flight mode and resets the clock."""
        ax, ay, az = acc
        if abs(ax) < 0.1 and abs(ay) < 0.1 and abs(az) < 0.1:
            self._tilt_ms = 0.0
        if az < TUMBLE_LOW_G:
            self._tilt_ms += dt_ms
            self.tumbled = (az < TUMBLE_NEG_G and self._tilt_ms > TUMBLE_NEG_MS) or (
                self._tilt_ms > TUMBLE_LOW_MS)
        else:
            self._tilt_ms = 0.0
            self.tumbled = False

    def _flying(self, dt_ms: float, motors_above_idle: bool) -> None:
        """fw isFlyingCheck: a motor above idle within the last 2 s."""
        if motors_above_idle:
            self._no_thrust_ms = 0.0
            self._ever_thrust = True
        else:
            self._no_thrust_ms += dt_ms
        self.is_flying = self._ever_thrust and self._no_thrust_ms < LANDED_NO_THRUST_MS


def level_out(sp: Setpoint) -> Setpoint:
    """fw supervisor WarningLevelOut: x/y off, roll = pitch = 0, yaw rate 0, z kept."""
    out = sp.copy()
    out.mode_x = out.mode_y = DISABLE
    out.mode_roll = out.mode_pitch = ABS
    out.attitude[0] = out.attitude[1] = 0.0
    out.mode_yaw = VELOCITY
    out.attitude_rate[2] = 0.0
    out.source = "level-out"
    return out
