"""The firmware's general TOC: log variables and parameters a ground station and cfclient use.

Names, C types and defaults as the Crazyflie firmware registers them (bitcraze/crazyflie-firmware
2026.08, `src/modules/src/stabilizer.c`, `power_distribution_quadrotor.c`, `motors.c`,
`pm_stm32f4.c`, `supervisor.c`, `commander.c`, `crtp_commander_high_level.c`,
`deck/drivers/src/*.c`, `kalman*.c`) and
crtp-protocol.md §4.4 (what cfclient reads). The INDI groups (``ctrlINDI.*``, ``posCtrlIndi.*``)
live in :mod:`cfindi.fw.names`. Frames/units are the firmware's (ENU world, FLU body, degrees,
legacy pitch: + nose up); convert with :mod:`cfindi.frames`.

Type strings are cflib's names (``LogTocElement.types`` / ``ParamTocElement.types``).
"""
from __future__ import annotations

from dataclasses import dataclass

from cflib.crazyflie.log import LogTocElement
from cflib.crazyflie.param import ParamTocElement

from cfindi.fw.names import (  # noqa: F401  (re-exported: the general TOC's names for them)
    CONTROLLER_AUTO, CONTROLLER_INDI, CONTROLLER_MELLINGER, CONTROLLER_PID, ParamSpec,
)

def _cflib_type_codes(table: dict) -> dict[str, int]:
    """cflib's TOC type table ``{code: (name, struct format, size)}`` as ``{name: code}``."""
    return {name: code for code, (name, *_rest) in table.items()}


#: Log TOC type codes (fw ``log.h``), from cflib's own table (``LogTocElement.types``).
LOG_TYPE_CODES: dict[str, int] = _cflib_type_codes(LogTocElement.types)
#: Param TOC low-nibble type codes (fw ``param.h``), from cflib's ``ParamTocElement.types``.
PARAM_TYPE_CODES: dict[str, int] = _cflib_type_codes(ParamTocElement.types)
#: struct format per C type name, from cflib's tables (log and param types together).
STRUCT_FMT: dict[str, str] = {name: fmt for table in (LogTocElement.types, ParamTocElement.types)
                              for name, fmt, *_ in table.values()}
FLOAT_TYPES = ("float", "double", "FP16")


def c_value(ctype: str, value: float | int) -> float | int:
    """``value`` as C stores it in ``ctype``: floats rounded to the type's width (out of range
    -> ±inf), integers truncated and wrapped to the type's size (two's complement).

    The one C-type conversion of the project: :class:`cfindi.fw.params.ParamStore` stores every
    value through it (under either policy) and the log TOC packs with the same formats.
    """
    import struct

    fmt = STRUCT_FMT[ctype]
    if ctype in FLOAT_TYPES:
        v = float(value)
        try:
            return struct.unpack(fmt, struct.pack(fmt, v))[0]
        except (OverflowError, struct.error):
            return float("inf") if v > 0 else float("-inf")
    v = int(value)
    size = struct.calcsize(fmt)
    v &= (1 << (8 * size)) - 1
    if ctype.startswith("int") and v >= 1 << (8 * size - 1):
        v -= 1 << (8 * size)
    return v


def int_range(ctype: str) -> tuple[int, int]:
    """(min, max) of an integer C type."""
    import struct

    bits = 8 * struct.calcsize(STRUCT_FMT[ctype])
    return (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if ctype.startswith("int") else (
        0, (1 << bits) - 1)


PARAM_EXTENDED = 0x10  #: type flag: extended type follows (persistent)
PARAM_CORE = 0x20  #: type flag: core parameter (stable API)
PARAM_RO = 0x40  #: type flag: read-only
EXTENDED_PERSISTENT = 0x01  #: extended-type bit: stored in EEPROM on request

#: where the defaults of :data:`PARAMS` come from
SRC_GENERAL = "crazyflie-firmware 2026.08 PARAM_GROUP definitions (files in this module's docstring)"


@dataclass(frozen=True, slots=True)
class LogVarSpec:
    """A firmware log variable: ``name`` = "group.name", ``ctype`` a key of LOG_TYPE_CODES."""

    name: str
    ctype: str
    unit: str = ""
    doc: str = ""


def _ps(name: str, ctype: str, default: float | int, **kw) -> ParamSpec:
    """A general-TOC :class:`ParamSpec` (source :data:`SRC_GENERAL`)."""
    return ParamSpec(name, ctype, default, source=SRC_GENERAL, **kw)


def _f(group: str, names: str, unit: str, doc: str = "", ctype: str = "float") -> list[LogVarSpec]:
    return [LogVarSpec(f"{group}.{n}", ctype, unit, doc) for n in names.split()]


#: General log TOC (everything but the INDI groups and the mock's sim.* group).
LOG_VARS: tuple[LogVarSpec, ...] = tuple(
    _f("stateEstimate", "x y z", "m", "position, world ENU")
    + _f("stateEstimate", "vx vy vz", "m/s", "velocity, world ENU")
    + _f("stateEstimate", "ax ay az", "g", "acceleration, world ENU; az without gravity")
    + _f("stateEstimate", "roll pitch yaw", "deg", "attitude; pitch + nose up, yaw + CCW")
    + _f("stateEstimate", "qx qy qz qw", "", "quaternion body FLU -> world ENU")
    + _f("stateEstimateZ", "x y z", "mm", "position, world ENU", "int16_t")
    + _f("stateEstimateZ", "vx vy vz", "mm/s", "velocity, world ENU", "int16_t")
    + _f("stateEstimateZ", "ax ay az", "mm/s^2", "acceleration, world; az includes gravity",
         "int16_t")
    + [LogVarSpec("stateEstimateZ.quat", "uint32_t", "", "compressed quaternion (quatcompress.h)")]
    + _f("stateEstimateZ", "rateRoll ratePitch rateYaw", "mrad/s",
         "gyro.x, -gyro.y, gyro.z", "int16_t")
    + _f("stabilizer", "roll pitch yaw", "deg", "same as stateEstimate")
    + _f("stabilizer", "thrust", "motor units", "control.thrust")
    + _f("acc", "x y z", "g", "accelerometer, body FLU, 30 Hz LPF, +1 on z at rest")
    + _f("gyro", "x y z", "deg/s", "gyro, body FLU, 80 Hz LPF")
    + _f("motor", "m1 m2 m3 m4", "0..65535", "final PWM ratio", "uint16_t")
    + _f("motor", "m1req m2req m3req m4req", "", "after battery compensation, before cap",
         "int32_t")
    + [LogVarSpec("stabilizer.intToOut", "uint32_t", "us",
                  "sensor interrupt to motor output latency (stabilizer.c inToOutLatency)")]
    # controller_pid.c: updated only while the PID controller runs (static variables)
    + _f("controller", "cmd_thrust cmd_roll cmd_pitch cmd_yaw", "motor units",
         "PID controller output")
    + _f("controller", "r_roll r_pitch r_yaw", "rad/s", "gyro as the PID uses it")
    + _f("controller", "accelz", "g", "acc.z") + _f("controller", "actuatorThrust", "motor units")
    + _f("controller", "roll pitch yaw", "deg", "PID attitudeDesired")
    + _f("controller", "rollRate pitchRate yawRate", "deg/s", "PID rateDesired")
    + [LogVarSpec("controller.ctr_yaw", "int16_t", "", "control.yaw (stabilizer.c)")]
    + _f("ctrltarget", "x y z", "m", "setpoint position")
    + _f("ctrltarget", "vx vy vz", "m/s", "setpoint velocity")
    + _f("ctrltarget", "ax ay az", "m/s^2", "setpoint acceleration")
    + _f("ctrltarget", "roll pitch", "deg", "setpoint.attitude.roll/pitch")
    + _f("ctrltarget", "yaw", "deg/s", "setpoint.attitudeRate.yaw (as the firmware logs it)")
    + _f("ctrltarget", "thrust", "motor units", "setpoint.thrust")
    + _f("ctrltarget", "mode_x mode_y mode_z mode_roll mode_pitch mode_yaw mode_quat", "",
         "setpoint.mode.* (0 disable, 1 abs, 2 velocity)", "uint8_t")
    + [LogVarSpec("pm.vbat", "float", "V", "battery voltage"),
       LogVarSpec("pm.vbatMV", "uint16_t", "mV", "battery voltage"),
       LogVarSpec("pm.extVbat", "float", "V", "external battery voltage (no sensor: 0)"),
       LogVarSpec("pm.extVbatMV", "uint16_t", "mV", "external battery voltage"),
       LogVarSpec("pm.extCurr", "float", "A", "external current sensor (no sensor: 0)"),
       LogVarSpec("pm.chargeCurrent", "float", "A", "charge current (not charging: 0)"),
       LogVarSpec("sys.testLogParam", "int8_t", "", "value of the system.testLogParam param"),
       LogVarSpec("supervisor.accNorm", "float", "g", "norm of the accelerometer reading"),
       LogVarSpec("memTst.errCntW", "uint32_t", "", "memory-tester write verification errors"),
       LogVarSpec("pm.state", "int8_t", "",
                  "0 battery, 1 charging, 2 charged, 3 low power, 4 shutdown"),
       LogVarSpec("pm.batteryLevel", "uint8_t", "%", "charge estimate"),
       LogVarSpec("sys.canfly", "uint8_t", "", "supervisor can fly"),
       LogVarSpec("sys.isFlying", "uint8_t", "", "supervisor is flying"),
       LogVarSpec("sys.isTumbled", "uint8_t", "", "supervisor tumbled"),
       LogVarSpec("supervisor.info", "uint16_t", "", "supervisor bitfield (cflib BIT_*)"),
       LogVarSpec("range.zrange", "uint16_t", "mm", "flow deck ToF range")]
    + _f("kalman", "varPX varPY varPZ", "m^2", "position variance")
    + _f("kalman", "stateX stateY stateZ", "m", "kalman state position")
)

_u8 = "uint8_t"

#: ``deck.bc*`` (u8, read-only; 1 when the deck is attached): one per deck driver in
#: ``src/deck/drivers/src/`` (bcLoadcell once), core flag as each driver declares it — the
#: list the firmware's simulation deck backend (``deck.c`` for CONFIG_PLATFORM_SIM) mirrors.
DECK_PARAMS: tuple[tuple[str, bool], ...] = (
    ("bcACS37800", False), ("bcActiveMarker", True), ("bcAI", True), ("bcBigQuad", True),
    ("bcBuzzer", True), ("bcCam", True), ("bcCamLink", False), ("bcColorLedBot", True),
    ("bcColorLedTop", True), ("bcCPPM", False), ("bcDWM1000", True), ("bcFlapperDeck", True),
    ("bcFlow", True), ("bcFlow2", True), ("bcGTGPS", False), ("bcLedRing", True),
    ("bcLhTester", False), ("bcLighthouse4", True), ("bcLoadcell", False), ("bcLoco", True),
    ("bcMultiranger", True), ("bcOA", False), ("bcServo", True), ("bcUSD", True),
    ("bcZRanger", True), ("bcZRanger2", True),
)
#: the deck flag the mock's flow deck sets (the thesis flew a Flow deck v2)
FLOW_DECK_PARAM = "deck.bcFlow2"

#: General param TOC (everything but the INDI groups and sim.*).
PARAMS: tuple[ParamSpec, ...] = (
    _ps("stabilizer.controller", _u8, 0, core=True,
              doc="0 auto, 1 PID, 2 Mellinger, 3 INDI, 4 Brescianini, 5 Lee"),
    _ps("stabilizer.estimator", _u8, 0, core=True, doc="0 auto, 1 complementary, 2 kalman"),
    _ps("stabilizer.stop", _u8, 0, core=True, doc="!= 0: emergency stop"),
    _ps("commander.enHighLevel", _u8, 0, core=True,
              doc="deprecated, no effect (fw commander.c); cfclient writes 1"),
    _ps("hlCommander.vtoff", "float", 0.5, core=True, unit="m/s",
              doc="default take-off velocity (with-velocity commands, velocity <= 0)"),
    _ps("hlCommander.vland", "float", 0.5, core=True, unit="m/s",
              doc="default landing velocity"),
    _ps("hlCommander.groupmask", _u8, 0, core=True, doc="group mask of this Crazyflie"),
    _ps("flightmode.althold", _u8, 0),
    _ps("flightmode.poshold", _u8, 0),
    _ps("flightmode.posSet", _u8, 0),
    _ps("flightmode.yawMode", _u8, 2, doc="0 carefree, 1 plus, 2 X (DEFAULT_YAW_MODE)"),
    _ps("flightmode.yawRst", _u8, 0, doc="carefree: reset front"),
    _ps("flightmode.stabModeRoll", _u8, 1, doc="RPYT: 1 angle, 0 rate"),
    _ps("flightmode.stabModePitch", _u8, 1, doc="RPYT: 1 angle, 0 rate"),
    _ps("flightmode.stabModeYaw", _u8, 0, doc="RPYT yaw: unused by the fw (always rate)"),
    _ps("cppm.rateRoll", "float", 720.0, persistent=True, unit="deg/s"),
    _ps("cppm.ratePitch", "float", 720.0, persistent=True, unit="deg/s"),
    _ps("cppm.rateYaw", "float", 400.0, persistent=True, unit="deg/s"),
    _ps("cppm.angRoll", "float", 50.0, persistent=True, unit="deg"),
    _ps("cppm.angPitch", "float", 50.0, persistent=True, unit="deg"),
    _ps("powerDist.idleThrust", "uint32_t", 0, persistent=True, doc="motor idle command"),
    _ps("motorPowerSet.enable", _u8, 0, doc="1: motors driven by m1..m4 below"),
    _ps("motorPowerSet.m1", "uint16_t", 0),
    _ps("motorPowerSet.m2", "uint16_t", 0),
    _ps("motorPowerSet.m3", "uint16_t", 0),
    _ps("motorPowerSet.m4", "uint16_t", 0),
    _ps("pm.lowVoltage", "float", 3.2, persistent=True, core=True, unit="V"),
    _ps("pm.criticalLowVoltage", "float", 3.0, persistent=True, core=True, unit="V"),
    _ps("supervisor.infdmp", _u8, 0, doc="1: dump the supervisor state to the console"),
    _ps("supervisor.prefltTimeout", "uint16_t", 30000, persistent=True, unit="ms",
              doc="armed time allowed before flying (fw supervisor.c)"),
    _ps("supervisor.landedTimeout", "uint16_t", 3000, persistent=True, unit="ms"),
    _ps("supervisor.tmblChckEn", _u8, 1, persistent=True, doc="tumble check enable"),
    _ps("supervisor.spinupTimeout", "uint16_t", 2000, persistent=True, unit="ms",
              doc="arming spin-up time (ARMING_SPINUP_TIMEOUT_MS)"),
    _ps("supervisor.crashDetectGs", "float", 0.0, persistent=True, unit="g",
              doc="crash detection threshold on |acc| - 1 g (0: off)"),
    _ps("system.selftestPassed", "int8_t", 1, readonly=True, core=True),
    _ps("system.forceArm", _u8, 0),
    _ps("system.testLogParam", _u8, 0, doc="sets the sys.testLogParam log variable"),
    _ps("system.taskDump", _u8, 0),
    _ps("system.storageStats", _u8, 0),
    _ps("health.startPropTest", _u8, 0),
    _ps("health.startBatTest", _u8, 0),
    _ps("kalman.resetEstimation", _u8, 0, doc="1: reset the estimate (reads back 0)"),
    _ps("crtpsrv.echoDelay", "uint16_t", 0, unit="ms"),
    _ps("ring.effect", _u8, 6, persistent=True),
    _ps("ring.neffect", "uint32_t", 20, readonly=True),
    _ps("ring.headlightEnable", _u8, 0, doc="LED-ring headlight (read by cfclient)"),
    _ps("memTst.resetW", _u8, 0, doc="1: zero memTst.errCntW at the next tester write"),
    *(_ps(f"deck.{n}", _u8, 0, readonly=True, core=core) for n, core in DECK_PARAMS),
    _ps("firmware.revision0", "uint32_t", 0x2A18FC29, readonly=True, core=True,
              doc="first 8 hex digits of the git revision (2a18fc29 = 2026.08)"),
    _ps("firmware.revision1", "uint16_t", 0, readonly=True, core=True),
    _ps("firmware.modified", _u8, 0, readonly=True, core=True),
    _ps("imu_sensors.BMI088", _u8, 1, readonly=True),
    _ps("imu_sensors.BMP3XX", _u8, 1, readonly=True),
)

#: Controller enum (fw ``controller.h`` ControllerType): :mod:`cfindi.fw.names`, imported above.

#: Firmware identity answered on platform 13:1 (fw ``platformservice.c``; crtp.h).
CRTP_PROTOCOL_VERSION = 12
FIRMWARE_TAG = "2026.08"
DEVICE_TYPE_NAME = "Crazyflie 2.1"
LINK_SOURCE_NAME = b"Bitcraze Crazyflie"
