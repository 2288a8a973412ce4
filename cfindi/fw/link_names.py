"""Firmware names used by the link layer, the offboard loop and missions (one place).

Additive module next to :mod:`cfindi.fw.toc` (general TOC) and :mod:`cfindi.fw.names` (INDI
groups); tests/link/test_names.py checks every entry against those catalogues.
"""
from __future__ import annotations

# --- log variables (firmware units: ENU/FLU, m, m/s, g, deg) --------------------------------
POS = ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z")  #: m, world ENU
VEL = ("stateEstimate.vx", "stateEstimate.vy", "stateEstimate.vz")  #: m/s, world ENU
ACC = ("stateEstimate.ax", "stateEstimate.ay", "stateEstimate.az")  #: g, world, az w/o gravity
QUAT = ("stateEstimate.qx", "stateEstimate.qy", "stateEstimate.qz", "stateEstimate.qw")  #: FLU->ENU
RPY = ("stateEstimate.roll", "stateEstimate.pitch", "stateEstimate.yaw")  #: deg, legacy pitch
POS_Z = ("stateEstimateZ.x", "stateEstimateZ.y", "stateEstimateZ.z")  #: int16 mm
VEL_Z = ("stateEstimateZ.vx", "stateEstimateZ.vy", "stateEstimateZ.vz")  #: int16 mm/s
ACC_Z = ("stateEstimateZ.ax", "stateEstimateZ.ay", "stateEstimateZ.az")  #: int16 mm/s^2, az w/ g
QUAT_Z = "stateEstimateZ.quat"  #: uint32 compressed quaternion
GYRO = ("gyro.x", "gyro.y", "gyro.z")  #: deg/s, body FLU
ACC_BODY = ("acc.x", "acc.y", "acc.z")  #: g, body FLU, includes gravity
MOTOR = ("motor.m1", "motor.m2", "motor.m3", "motor.m4")  #: uint16 PWM ratio
VBAT = "pm.vbat"  #: V
THRUST = "stabilizer.thrust"  #: motor units

# --- RPYT setpoint decoder (fw crtp_commander_rpyt.c) ----------------------------------------
RPYT_THRUST_MIN = 1000  #: a thrust below this is sent to the motors as 0
RPYT_THRUST_MAX = 60000  #: thrust cap of the decoder

# --- parameters ------------------------------------------------------------------------------
CONTROLLER = "stabilizer.controller"  #: uint8: 1 PID, 3 INDI
CONTROLLER_INDI = 3
CONTROLLER_PID = 1
STOP = "stabilizer.stop"  #: uint8, != 0 emergency stop
OUTER_LOOP_ACTIVE = "ctrlINDI.outerLoopActive"  #: uint8 0/1
EN_HIGH_LEVEL = "commander.enHighLevel"  #: uint8
INDI_GROUPS = ("ctrlINDI", "posCtrlIndi")  #: parameter groups of the firmware INDI

# --- mock-only sim.* group (mock/vehicle_io.py: ground truth and disturbance injection) -------
SIM_POS = ("sim.x", "sim.y", "sim.z")  #: true position [m], firmware world ENU
SIM_NEAREST = "sim.nearest"  #: shared mock world: true distance to the nearest other vehicle [m]
SIM_MIN_SEP = "sim.minSep"  #: shared mock world: true minimum separation of any pair so far [m]
SIM_ADD_MASS = "sim.addMass"  #: added mass [kg]
SIM_WIND = ("sim.windX", "sim.windY", "sim.windZ")  #: wind [m/s], firmware world ENU
SIM_SILENT_MS = "sim.silentMs"  #: uint16: link silent for that long [ms]
