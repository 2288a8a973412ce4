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

#: Log TOC type codes (fw ``log.h``), from cflib's table ``LogTocElement.types``.
LOG_TYPE_CODES: dict[str, int] = {name: code for code, (name, *_) in LogTocElement.types.items()}
#: Param TOC low-nibble type codes (fw ``param.h``), from cflib's ``ParamTocElement.types``.
PARAM_TYPE_CODES: dict[str, int] = {name: code
                                    for code, (name, *_) in ParamTocElement.types.items()}
PARAM_EXTENDED = 0x10  #: type flag: extended type follows (persistent)
PARAM_CORE = 0x20  #: type flag: core parameter (stable API)
PARAM_RO = 0x40  #: type flag: read-only
EXTENDED_PERSISTENT = 0x01  #: extended-type bit: stored in EEPROM on request


@dataclass(frozen=True, slots=True)
class LogVarSpec:
    """A firmware log variable: ``name`` = "group.name", ``ctype`` a key of LOG_TYPE_CODES."""

    name: str
    ctype: str
    unit: str = ""
    doc: str = ""


@dataclass(frozen=True, slots=True)
class ParamSpec:
    """A firmware parameter with its default value (the firmware's boot value) and flags."""

    name: str
    ctype: str
    default: float | int
    readonly: bool = False
    persistent: bool = False
    core: bool = False
    unit: str = ""
    doc: str = ""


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
    + _f("controller", "cmd_thrust cmd_roll cmd_pitch cmd_yaw", "motor units", "controller output")
    + _f("ctrltarget", "x y z", "m", "setpoint position")
    + _f("ctrltarget", "vx vy vz", "m/s", "setpoint velocity")
    + _f("ctrltarget", "ax ay az", "m/s^2", "setpoint acceleration")
    + _f("ctrltarget", "roll pitch", "deg", "setpoint.attitude.roll/pitch")
    + _f("ctrltarget", "yaw", "deg/s", "setpoint.attitudeRate.yaw (as the firmware logs it)")
    + [LogVarSpec("pm.vbat", "float", "V", "battery voltage"),
       LogVarSpec("pm.vbatMV", "uint16_t", "mV", "battery voltage"),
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

#: General param TOC (everything but the INDI groups and sim.*).
PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("stabilizer.controller", _u8, 0, core=True,
              doc="0 auto, 1 PID, 2 Mellinger, 3 INDI, 4 Brescianini, 5 Lee"),
    ParamSpec("stabilizer.estimator", _u8, 0, core=True, doc="0 auto, 1 complementary, 2 kalman"),
    ParamSpec("stabilizer.stop", _u8, 0, core=True, doc="!= 0: emergency stop"),
    ParamSpec("commander.enHighLevel", _u8, 0, core=True,
              doc="deprecated, no effect (fw commander.c); cfclient writes 1"),
    ParamSpec("hlCommander.vtoff", "float", 0.5, core=True, unit="m/s",
              doc="default take-off velocity (with-velocity commands, velocity <= 0)"),
    ParamSpec("hlCommander.vland", "float", 0.5, core=True, unit="m/s",
              doc="default landing velocity"),
    ParamSpec("hlCommander.groupmask", _u8, 0, core=True, doc="group mask of this Crazyflie"),
    ParamSpec("flightmode.althold", _u8, 0),
    ParamSpec("flightmode.poshold", _u8, 0),
    ParamSpec("flightmode.posSet", _u8, 0),
    ParamSpec("flightmode.yawMode", _u8, 2, doc="0 carefree, 1 plus, 2 X (DEFAULT_YAW_MODE)"),
    ParamSpec("flightmode.yawRst", _u8, 0, doc="carefree: reset front"),
    ParamSpec("flightmode.stabModeRoll", _u8, 1, doc="RPYT: 1 angle, 0 rate"),
    ParamSpec("flightmode.stabModePitch", _u8, 1, doc="RPYT: 1 angle, 0 rate"),
    ParamSpec("flightmode.stabModeYaw", _u8, 0, doc="RPYT yaw: unused by the fw (always rate)"),
    ParamSpec("cppm.rateRoll", "float", 720.0, persistent=True, unit="deg/s"),
    ParamSpec("cppm.ratePitch", "float", 720.0, persistent=True, unit="deg/s"),
    ParamSpec("cppm.rateYaw", "float", 400.0, persistent=True, unit="deg/s"),
    ParamSpec("cppm.angRoll", "float", 50.0, persistent=True, unit="deg"),
    ParamSpec("cppm.angPitch", "float", 50.0, persistent=True, unit="deg"),
    ParamSpec("powerDist.idleThrust", "uint32_t", 0, persistent=True, doc="motor idle command"),
    ParamSpec("motorPowerSet.enable", _u8, 0, doc="1: motors driven by m1..m4 below"),
    ParamSpec("motorPowerSet.m1", "uint16_t", 0),
    ParamSpec("motorPowerSet.m2", "uint16_t", 0),
    ParamSpec("motorPowerSet.m3", "uint16_t", 0),
    ParamSpec("motorPowerSet.m4", "uint16_t", 0),
    ParamSpec("pm.lowVoltage", "float", 3.2, persistent=True, unit="V"),
    ParamSpec("pm.criticalLowVoltage", "float", 3.0, persistent=True, unit="V"),
    ParamSpec("supervisor.infdmp", _u8, 0, doc="1: dump the supervisor state to the console"),
    ParamSpec("supervisor.prefltTimeout", "uint16_t", 30000, persistent=True, unit="ms",
              doc="armed time allowed before flying (fw supervisor.c)"),
    ParamSpec("supervisor.landedTimeout", "uint16_t", 3000, persistent=True, unit="ms"),
    ParamSpec("supervisor.tmblChckEn", _u8, 1, persistent=True, doc="tumble check enable"),
    ParamSpec("system.forceArm", _u8, 0),
    ParamSpec("system.taskDump", _u8, 0),
    ParamSpec("system.storageStats", _u8, 0),
    ParamSpec("health.startPropTest", _u8, 0),
    ParamSpec("health.startBatTest", _u8, 0),
    ParamSpec("kalman.resetEstimation", _u8, 0, doc="1: reset the estimate (reads back 0)"),
    ParamSpec("crtpsrv.echoDelay", "uint16_t", 0, unit="ms"),
    ParamSpec("ring.effect", _u8, 6, persistent=True),
    ParamSpec("ring.neffect", "uint32_t", 20, readonly=True),
    ParamSpec("ring.headlightEnable", _u8, 0, doc="LED-ring headlight (read by cfclient)"),
    ParamSpec("deck.bcFlow", _u8, 0, readonly=True, core=True),
    ParamSpec("deck.bcFlow2", _u8, 1, readonly=True, core=True, doc="a flow deck v2 is fitted"),
    ParamSpec("deck.bcZRanger", _u8, 0, readonly=True, core=True),
    ParamSpec("deck.bcZRanger2", _u8, 0, readonly=True, core=True),
    ParamSpec("deck.bcLighthouse4", _u8, 0, readonly=True, core=True),
    ParamSpec("deck.bcLoco", _u8, 0, readonly=True, core=True),
    ParamSpec("deck.bcDWM1000", _u8, 0, readonly=True, core=True),
    ParamSpec("deck.bcLedRing", _u8, 0, readonly=True, core=True),
    ParamSpec("firmware.revision0", "uint32_t", 0x2A18FC29, readonly=True, core=True,
              doc="first 8 hex digits of the git revision (2a18fc29 = 2026.08)"),
    ParamSpec("firmware.revision1", "uint16_t", 0, readonly=True, core=True),
    ParamSpec("firmware.modified", _u8, 0, readonly=True, core=True),
    ParamSpec("imu_sensors.BMI088", _u8, 1, readonly=True),
    ParamSpec("imu_sensors.BMP3XX", _u8, 1, readonly=True),
)

#: Controller enum (fw ``controller.h`` ControllerType).
CONTROLLER_AUTO, CONTROLLER_PID, CONTROLLER_MELLINGER, CONTROLLER_INDI = 0, 1, 2, 3

#: Firmware identity answered on platform 13:1 (fw ``platformservice.c``; crtp.h).
CRTP_PROTOCOL_VERSION = 12
FIRMWARE_TAG = "2026.08"
DEVICE_TYPE_NAME = "Crazyflie 2.1"
LINK_SOURCE_NAME = b"Bitcraze Crazyflie"
