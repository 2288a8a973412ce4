"""Firmware names of the INDI controllers, in ONE place: ``ctrlINDI.*``, ``posCtrlIndi.*``
parameters and log variables, ``stabilizer.controller``, and the compile-time constants of the
firmware-form controller.

Source: bitcraze/crazyflie-firmware 2026.08 (HEAD 2a18fc29), ``controller_indi.c/.h``,
``position_controller_indi.c/.h``, ``controller.h``, ``platform_defaults_cf2.h`` as described
in docs/reference/firmware-indi.md (sections cited per entry) and checked against those
firmware source files. All INDI params are volatile, non-core (``PARAM_ADD``).
Type strings are cflib's (``ParamTocElement.types`` / ``LogTocElement.types``), the same
vocabulary as :mod:`cfindi.fw.toc`.
"""
from __future__ import annotations

from dataclasses import dataclass

SRC_INNER = "controller_indi.c/.h (firmware-indi.md 1.4)"
SRC_OUTER = "position_controller_indi.c/.h (firmware-indi.md 2.2)"
SRC_INNER_LOG = "controller_indi.c LOG_GROUP ctrlINDI (firmware-indi.md 1.5)"
SRC_OUTER_LOG = "position_controller_indi.c LOG_GROUP posCtrlIndi (firmware-indi.md 2.3)"


@dataclass(frozen=True, slots=True)
class ParamSpec:
    """A firmware parameter definition: full cflib name, C type, boot default, unit, meaning,
    the document the default comes from, the param.h flags. The one definition type of the
    INDI/PID catalogue here and the general TOC (:data:`cfindi.fw.toc.PARAMS`)."""

    name: str
    ctype: str
    default: float | int
    unit: str = ""
    doc: str = ""
    source: str = ""
    readonly: bool = False
    persistent: bool = False
    core: bool = False


FwParam = ParamSpec  #: the name the INDI/PID catalogue's users know


@dataclass(frozen=True, slots=True)
class FwLog:
    """A firmware log variable: full cflib name, C type, unit, content, source."""

    name: str
    ctype: str
    unit: str
    doc: str
    source: str


def _p(name: str, default: float, unit: str, doc: str, src: str = SRC_INNER,
       ctype: str = "float") -> FwParam:
    return FwParam(name, ctype, default, unit, doc, src)


# ---------------------------------------------------------------- parameters ----------------
#: ``ctrlINDI`` (18 entries, firmware order).
CTRL_INDI_PARAMS: tuple[FwParam, ...] = (
    _p("ctrlINDI.thrust_threshold", 300.0, "motor units",
       "below this thrust the INDI state and outputs are zeroed"),
    _p("ctrlINDI.bound_ctrl_input", 32000.0, "motor units", "±clamp on u_in p, q, r"),
    _p("ctrlINDI.g1_p", 0.0066146, "rad/s^2 per unit", "roll control effectiveness"),
    _p("ctrlINDI.g1_q", 0.0052125, "rad/s^2 per unit", "pitch control effectiveness"),
    _p("ctrlINDI.g1_r", 0.001497, "rad/s^2 per unit", "yaw control effectiveness"),
    _p("ctrlINDI.g2", 0.000043475, "rad/s^2 per unit per step", "yaw rotor-inertia term"),
    _p("ctrlINDI.ref_err_p", 5.0, "1/s", "attitude -> rate gain, roll"),
    _p("ctrlINDI.ref_err_q", 5.0, "1/s", "attitude -> rate gain, pitch"),
    _p("ctrlINDI.ref_err_r", 5.0, "1/s", "attitude -> rate gain, yaw"),
    _p("ctrlINDI.ref_rate_p", 24.0, "1/s", "rate -> angular-acceleration gain, roll"),
    _p("ctrlINDI.ref_rate_q", 24.0, "1/s", "rate -> angular-acceleration gain, pitch"),
    _p("ctrlINDI.ref_rate_r", 24.0, "1/s", "rate -> angular-acceleration gain, yaw"),
    _p("ctrlINDI.act_dyn_p", 0.03149, "-", "alpha of the first-order actuator model per 2 ms, roll"),
    _p("ctrlINDI.act_dyn_q", 0.03149, "-", "alpha, pitch"),
    _p("ctrlINDI.act_dyn_r", 0.03149, "-", "alpha, yaw"),
    _p("ctrlINDI.filt_cutoff", 8.0, "Hz", "Butterworth cutoff for p, q (gyro and u); init only"),
    _p("ctrlINDI.filt_cutoff_r", 8.0, "Hz", "Butterworth cutoff for r; init only"),
    _p("ctrlINDI.outerLoopActive", 1, "bool", "1: outer INDI gives attitude and thrust; "
       "0: legacy PID position loop (degrees-as-radians bug, 6.3)", ctype="uint8_t"),
)

#: ``posCtrlIndi`` (7 entries).
POS_CTRL_INDI_PARAMS: tuple[FwParam, ...] = (
    _p("posCtrlIndi.K_xi_x", 1.0, "1/s", "position -> velocity P gain x", SRC_OUTER),
    _p("posCtrlIndi.K_xi_y", 1.0, "1/s", "position -> velocity P gain y", SRC_OUTER),
    _p("posCtrlIndi.K_xi_z", 1.0, "1/s", "position -> velocity P gain z", SRC_OUTER),
    _p("posCtrlIndi.K_dxi_x", 5.0, "1/s", "velocity -> acceleration P gain x", SRC_OUTER),
    _p("posCtrlIndi.K_dxi_y", 5.0, "1/s", "velocity -> acceleration P gain y", SRC_OUTER),
    _p("posCtrlIndi.K_dxi_z", 5.0, "1/s", "velocity -> acceleration P gain z", SRC_OUTER),
    _p("posCtrlIndi.pq_clamping", 10.0, "deg", "± limit on phi_c, theta_c", SRC_OUTER),
)

#: ``stabilizer.controller`` (PARAM_UINT8, core). 0 = auto (PID unless built with INDI).
STABILIZER_CONTROLLER = FwParam(
    "stabilizer.controller", "uint8_t", 0, "enum",
    "0 auto, 1 PID, 2 Mellinger, 3 INDI, 4 Brescianini, 5 Lee; writing a new value re-inits",
    "controller.h ControllerType, stabilizer.c (firmware-indi.md 3.1)", core=True)
CONTROLLER_AUTO, CONTROLLER_PID, CONTROLLER_MELLINGER, CONTROLLER_INDI = 0, 1, 2, 3

INDI_PARAMS: tuple[FwParam, ...] = CTRL_INDI_PARAMS + POS_CTRL_INDI_PARAMS
ALL_PARAMS: tuple[FwParam, ...] = INDI_PARAMS + (STABILIZER_CONTROLLER,)
PARAM_BY_NAME: dict[str, FwParam] = {p.name: p for p in ALL_PARAMS}
#: Order of the float parameter vector of the firmware-form INDI (cfindi.fw.indi).
INDI_PARAM_NAMES: tuple[str, ...] = tuple(p.name for p in INDI_PARAMS)


# ---------------------------------------------------------------- log variables -------------
def _l(group: str, names: str, unit: str, doc: str, src: str) -> list[FwLog]:
    return [FwLog(f"{group}.{n}", "float", unit, doc, src) for n in names.split()]


CTRL_INDI_LOGS: tuple[FwLog, ...] = tuple(
    _l("ctrlINDI", "cmd_thrust", "motor units", "thrust passed to the mixer", SRC_INNER_LOG)
    + _l("ctrlINDI", "cmd_roll cmd_pitch cmd_yaw", "motor units",
         "u_in p/q/r (float, before int16 truncation)", SRC_INNER_LOG)
    + _l("ctrlINDI", "r_roll r_pitch r_yaw", "rad/s",
         "unfiltered body rate; firmware bug: all three point to p", SRC_INNER_LOG)
    + _l("ctrlINDI", "u_act_dyn_p u_act_dyn_q u_act_dyn_r", "motor units",
         "actuator-model output", SRC_INNER_LOG)
    + _l("ctrlINDI", "du_p du_q du_r", "motor units", "increment du", SRC_INNER_LOG)
    + _l("ctrlINDI", "ang_accel_ref_p ang_accel_ref_q ang_accel_ref_r", "rad/s^2",
         "nu (virtual input)", SRC_INNER_LOG)
    + _l("ctrlINDI", "rate_d[0] rate_d[1] rate_d[2]", "rad/s^2",
         "angular acceleration from the filtered gyro", SRC_INNER_LOG)
    + _l("ctrlINDI", "uf_p uf_q uf_r", "motor units", "H-filtered actuator state", SRC_INNER_LOG)
    + _l("ctrlINDI", "Omega_f_p Omega_f_q Omega_f_r", "rad/s", "H-filtered body rates",
         SRC_INNER_LOG)
    + _l("ctrlINDI", "n_p n_q n_r", "rad", "attitude references of the inner loop (NED)",
         SRC_INNER_LOG)
)

POS_CTRL_INDI_LOGS: tuple[FwLog, ...] = tuple(
    _l("posCtrlIndi", "posRef_x posRef_y posRef_z", "m", "position reference (NED; modeAbs only)",
       SRC_OUTER_LOG)
    + _l("posCtrlIndi", "velS_x velS_y velS_z", "m/s", "velocity (NED)", SRC_OUTER_LOG)
    + _l("posCtrlIndi", "velRef_x velRef_y velRef_z", "m/s", "velocity reference (NED)",
         SRC_OUTER_LOG)
    + _l("posCtrlIndi", "angS_roll angS_pitch angS_yaw", "rad", "attitude, unfiltered, yaw negated",
         SRC_OUTER_LOG)
    + _l("posCtrlIndi", "angF_roll angF_pitch angF_yaw", "rad", "attitude, 8 Hz filtered",
         SRC_OUTER_LOG)
    + _l("posCtrlIndi", "accRef_x accRef_y accRef_z", "m/s^2", "acceleration reference (NED)",
         SRC_OUTER_LOG)
    + _l("posCtrlIndi", "accS_x accS_y accS_z", "m/s^2", "specific force, body FRD", SRC_OUTER_LOG)
    + _l("posCtrlIndi", "accF_x accF_y accF_z", "m/s^2", "specific force, filtered, body",
         SRC_OUTER_LOG)
    + _l("posCtrlIndi", "accFT_x accFT_y accFT_z", "m/s^2", "filtered, rotated to NED, +g on z",
         SRC_OUTER_LOG)
    + _l("posCtrlIndi", "accErr_x accErr_y accErr_z", "m/s^2", "acceleration error", SRC_OUTER_LOG)
    + _l("posCtrlIndi", "phi_tilde theta_tilde", "rad", "attitude increments", SRC_OUTER_LOG)
    + _l("posCtrlIndi", "T_tilde", "motor units", "thrust increment", SRC_OUTER_LOG)
    + _l("posCtrlIndi", "T_inner", "motor units", "H then A of the previous command", SRC_OUTER_LOG)
    + _l("posCtrlIndi", "T_inner_f", "motor units", "H of the previous command", SRC_OUTER_LOG)
    + _l("posCtrlIndi", "T_incremented", "motor units", "thrust sent to the inner loop",
         SRC_OUTER_LOG)
    + _l("posCtrlIndi", "cmd_phi cmd_theta", "rad", "attitude commands to the inner loop",
         SRC_OUTER_LOG)
)

INDI_LOGS: tuple[FwLog, ...] = CTRL_INDI_LOGS + POS_CTRL_INDI_LOGS
LOG_BY_NAME: dict[str, FwLog] = {v.name: v for v in INDI_LOGS}

# ---------------------------------------------------------------- compile-time constants ----
K_THR = 0.00024730  #: m/s^2 of specific force per motor unit (position_controller_indi.c, 2.1)
POSITION_INDI_FILT_CUTOFF = 8.0  #: Hz, outer-loop Butterworth (position_controller_indi.h)
ALPHA_POS = 0.03149  #: outer actuator model, = STABILIZATION_INDI_ACT_DYN_P (2.1 step 12)
MIN_THRUST = 0.0  #: outer T_c clamp [motor units] (position_controller_indi.h)
MAX_THRUST = 60000.0  #: outer T_c clamp [motor units]
GRAVITY_FW = 9.81  #: the controllers' literal 9.81f
ATTITUDE_RATE = 500  #: Hz (stabilizer_types.h)
POSITION_RATE = 100  #: Hz
MAIN_LOOP_RATE = 1000  #: Hz (RATE_MAIN_LOOP)
BUTTERWORTH_Q = 0.7071  #: filter.h init_butterworth_2_low_pass

# setpoint modes (stabilizer_types.h stab_mode_t)
MODE_DISABLE, MODE_ABS, MODE_VELOCITY = 0, 1, 2

# power chain, CF 2.1 with 2.1+ props (platform_defaults_cf2.h, firmware-indi.md 4.1, 4.3)
THRUST_MAX_N = 0.12  #: N per motor at command 65535 (battery compensated)
THRUST_MIN_N = 0.012817578393224994  #: N per motor; below it the compensated output is 0
VMOTOR2THRUST = (-0.02476537915958403, 0.06523793527519485, -0.026792504967750107,
                 0.006776789303971145)  #: thrust [N] = c0 + c1 V + c2 V^2 + c3 V^3
VBAT_FILTER_ALPHA = 0.01  #: supply-voltage low-pass per 1 kHz step (stabilizer.c)
VBAT_INIT = 4.2  #: V, initial filtered supply voltage
VBAT_MIN_COMP = 2.0  #: V; below it the compensated output is 0
UINT16_MAX = 65535
IDLE_THRUST = 0  #: powerDist.idleThrust (forced 0 without CONFIG_MOTORS_REQUIRE_ARMING)

# ---------------------------------------------------------------- PID baseline -------------
SRC_PID_GAINS = ("platform_defaults_cf2.h (PID_* defaults, read at 0555cb12) and "
                 "position_controller_pid.c / attitude_pid_controller.c PARAM groups (42f1a94b)")


def _g(group: str, prefix_names: str, values: tuple[float, ...], unit: str, doc: str,
       ctype: str = "float") -> list[FwParam]:
    return [FwParam(f"{group}.{n}", ctype, v, unit, doc, SRC_PID_GAINS, persistent=True)
            for n, v in zip(prefix_names.split(), values)]


#: Position/velocity PID (``posCtlPid``, ``velCtlPid``), kernel order of cfindi.fw.pid.
PID_POS_PARAMS: tuple[FwParam, ...] = tuple(
    _g("posCtlPid", "xKp xKi xKd xKff yKp yKi yKd yKff zKp zKi zKd zKff",
       (2.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 2.0, 0.5, 0.0, 0.0), "(m/s)/m",
       "position PID (body-yaw-aligned x, y; world z)")
    + _g("velCtlPid", "vxKp vxKi vxKd vxKFF vyKp vyKi vyKd vyKFF vzKp vzKi vzKd vzKFF",
         (25.0, 1.0, 0.0, 0.0, 25.0, 1.0, 0.0, 0.0, 25.0, 15.0, 0.0, 0.0), "deg/(m/s)",
         "velocity PID (x, y -> pitch/roll deg; z -> thrust/1000)")
    + _g("posCtlPid", "thrustBase thrustMin", (36000, 20000), "motor units",
         "hover thrust feed-forward, minimum thrust", ctype="uint16_t")
    + _g("posCtlPid", "rLimit pLimit", (20.0, 20.0), "deg", "roll/pitch limits")
    + _g("posCtlPid", "xVelMax yVelMax zVelMax", (1.0, 1.0, 1.0), "m/s", "velocity limits")
)
#: Attitude and rate PID (``pid_attitude``, ``pid_rate``), kernel order of cfindi.fw.pid.
PID_ATT_PARAMS: tuple[FwParam, ...] = tuple(
    _g("pid_attitude", "roll_kp roll_ki roll_kd roll_kff pitch_kp pitch_ki pitch_kd pitch_kff "
       "yaw_kp yaw_ki yaw_kd yaw_kff",
       (6.0, 3.0, 0.0, 0.0, 6.0, 3.0, 0.0, 0.0, 6.0, 1.0, 0.35, 0.0), "(deg/s)/deg",
       "attitude PID (500 Hz)")
    + _g("pid_rate", "roll_kp roll_ki roll_kd roll_kff pitch_kp pitch_ki pitch_kd pitch_kff "
         "yaw_kp yaw_ki yaw_kd yaw_kff",
         (250.0, 500.0, 2.5, 0.0, 250.0, 500.0, 2.5, 0.0, 120.0, 16.7, 0.0, 0.0),
         "motor units/(deg/s)", "rate PID (500 Hz)")
    + _g("pid_attitude", "yawMaxDelta", (0.0,), "deg", "0: yaw setpoint not limited")
)
PID_PARAMS: tuple[FwParam, ...] = PID_POS_PARAMS + PID_ATT_PARAMS
PARAM_BY_NAME.update({p.name: p for p in PID_PARAMS})
# compile-time PID constants (platform_defaults_cf2.h, pid.h, position_controller_pid.c)
PID_RATE_ILIMIT = (33.3, 33.3, 166.7)  #: rate PID integration limits roll, pitch, yaw
PID_ATT_ILIMIT = (20.0, 20.0, 360.0)  #: attitude PID integration limits
PID_DEFAULT_ILIMIT = 5000.0  #: DEFAULT_PID_INTEGRATION_LIMIT (position/velocity PIDs)
PID_POS_FILT_CUTOFF = 20.0  #: Hz, D-term lpf2p of the position/velocity PIDs (enabled)
PID_THRUST_SCALE = 1000.0  #: thrustScale
PID_LIMIT_OVERHEAD = 1.10  #: rpLimitOverhead = velMaxOverhead
