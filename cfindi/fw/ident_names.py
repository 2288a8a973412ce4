"""Firmware names used by identification and analysis (cfindi.ident, cfindi.analysis), one place.

Additive module next to :mod:`cfindi.fw.names` (INDI groups), :mod:`cfindi.fw.toc` (general TOC)
and :mod:`cfindi.fw.link_names`; ``tests/ident/test_names.py`` checks every firmware entry
against those catalogues. Tuples are per axis (roll/p, pitch/q, yaw/r) unless noted. ``SIM_*``
are simulator-only columns (``cfindi.sim.export``), not firmware variables.
"""
from __future__ import annotations

from cfindi.fw import link_names as _L

# ---- log variables -------------------------------------------------------------------------
GYRO = _L.GYRO                                  #: deg/s, body FLU
ACC_BODY = _L.ACC_BODY                          #: g, body FLU, includes gravity
RPY = _L.RPY                                    #: deg, legacy pitch (+ nose up), ENU yaw
STATE_Z_RATES = ("stateEstimateZ.rateRoll", "stateEstimateZ.ratePitch",
                 "stateEstimateZ.rateYaw")      #: int16 mrad/s (gyro.x, -gyro.y, gyro.z)
STATE_AZ = _L.ACC[2]                            #: g, world, gravity removed
THRUST = _L.THRUST                              #: stabilizer.thrust [motor units]
CMD_RPY_INDI = ("ctrlINDI.cmd_roll", "ctrlINDI.cmd_pitch", "ctrlINDI.cmd_yaw")  #: motor units
CMD_RPY_PID = ("controller.cmd_roll", "controller.cmd_pitch", "controller.cmd_yaw")
CMD_THRUST_INDI = "ctrlINDI.cmd_thrust"         #: motor units
CMD_THRUST_PID = "controller.cmd_thrust"        #: motor units
NU = ("ctrlINDI.ang_accel_ref_p", "ctrlINDI.ang_accel_ref_q",
      "ctrlINDI.ang_accel_ref_r")               #: ν [rad/s^2] (FRD)
RATE_D = ("ctrlINDI.rate_d[0]", "ctrlINDI.rate_d[1]", "ctrlINDI.rate_d[2]")  #: Ω̇_f [rad/s^2]
ACC_REF_Z = "posCtrlIndi.accRef_z"              #: reference acceleration, NED z [m/s^2]
ACC_FT_Z = "posCtrlIndi.accFT_z"                #: filtered acceleration, NED z (+g) [m/s^2]

# motor-level inputs (real logs hold no command columns)
MOTOR = _L.MOTOR                                #: uint16 PWM ratio after mixer + battery comp
# (types checked against bitcraze/crazyflie-firmware; file paths in that repository)
#: LOG_UINT32, src/drivers/src/motors.c ``LOG_GROUP_START(pwm)``: the PWM ratio written to the
#: timer (``motor_ratios``, after the mixer and the brushed battery compensation), 0..UINT16_MAX
PWM = ("pwm.m1_pwm", "pwm.m2_pwm", "pwm.m3_pwm", "pwm.m4_pwm")
#: LOG_UINT16 rotor speed [rpm], src/deck/drivers/src/rpm.c ``LOG_GROUP_START(rpm)`` (RPM deck)
RPM = ("rpm.m1", "rpm.m2", "rpm.m3", "rpm.m4")
VBAT = _L.VBAT                                  #: float [V]
#: LOG_UINT16 [mV], src/hal/src/pm_stm32f4.c ``LOG_GROUP_START(pm)`` (``batteryVoltageMV``)
VBAT_MV = "pm.vbatMV"
#: LOG_FLOAT, src/modules/src/crtp_localization_service.c ``LOG_GROUP_START(locSrv)``: the last
#: external *pose* packet (motion capture) as received — position [m] and quaternion
#: (qx, qy, qz, qw) in the firmware's world frame (ENU, body FLU); 6:0 position-only packets
#: update ``ext_pos``, not these
LOC_SRV = ("locSrv.x", "locSrv.y", "locSrv.z", "locSrv.qx", "locSrv.qy", "locSrv.qz",
           "locSrv.qw")

# ---- micro-SD deck (src/deck/drivers/src/usddeck.c) ------------------------------------------
#: the synchronous fixed-frequency log: ``on:fixedFrequency`` in config.txt, event id 0xFFFF
USD_FIXED_EVENT = "fixedFrequency"
USD_FIXED_EVENT_ID = 0xFFFF                     #: FIXED_FREQUENCY_EVENT_ID
#: event trigger of src/modules/src/estimator/estimator.c (``EVENTTRIGGER(estPose)``, no
#: payload): fired by every external pose measurement enqueued (``MeasurementTypePose``), i.e.
#: asynchronously at the rate the motion-capture feed arrives; log it with ``locSrv.*``
USD_POSE_EVENT = "estPose"
USD_MAX_VARS_PER_EVENT = 20                     #: MAX_USD_LOG_VARIABLES_PER_EVENT (extra skipped)
USD_MAX_EVENTS = 20                             #: MAX_USD_LOG_EVENTS
#: log groups the stabilizer tick *computes* (controller, power distribution, motor outputs): a
#: log record of a tick holds these as computed in that tick beside the sensor/state values the
#: tick started from (the mock's µSD recorder samples every other group one 1 kHz step earlier)
TICK_OUTPUT_GROUPS = ("pwm", "motor", "ctrlINDI", "controller", "stabilizer", "powerDist",
                      "ctrltarget", "ctrltargetZ")
USD_DECK = "deck.bcUSD"          #: u8 read-only, 1 when the µSD deck is attached (usddeck.c)
USD_CAN_LOG = "usd.canLog"       #: u8 read-only, non-zero if logging is possible (usddeck.c)
USD_LOGGING = "usd.logging"      #: u8, 1 starts logging to a new file, 0 stops (default 0)

# ---- parameters ----------------------------------------------------------------------------
G1 = ("ctrlINDI.g1_p", "ctrlINDI.g1_q", "ctrlINDI.g1_r")  #: rad/s^2 per motor unit
G2 = "ctrlINDI.g2"                              #: rad/s^2 per unit change per 2 ms step
ACT_DYN = ("ctrlINDI.act_dyn_p", "ctrlINDI.act_dyn_q", "ctrlINDI.act_dyn_r")  #: α at 500 Hz
FILT_CUTOFF = "ctrlINDI.filt_cutoff"            #: Hz (p, q)
FILT_CUTOFF_R = "ctrlINDI.filt_cutoff_r"        #: Hz (r)
K_THR_KEY = "K_thr"   #: compile-time constant (not a parameter): key in [not_uploadable]

# ---- simulator-only columns (cfindi.sim.export) --------------------------------------------
SIM_ACC_REF_Z = "sim.ctrl.acc_ref_z"            #: thesis-form reference acceleration, NED z
SIM_ACC_F_Z = "sim.ctrl.acc_f_z"                #: thesis-form filtered acceleration, NED z
#: commands reconstructed from motor PWM by cfindi.ident.motors (not firmware variables)
DERIVED_RPY = ("derived.cmd_roll", "derived.cmd_pitch", "derived.cmd_yaw")
DERIVED_THRUST = "derived.cmd_thrust"

#: Every firmware log variable / parameter named above (checked by the tests).
LOG_NAMES: tuple[str, ...] = (GYRO + ACC_BODY + RPY + STATE_Z_RATES + (STATE_AZ, THRUST)
                              + CMD_RPY_INDI + CMD_RPY_PID + (CMD_THRUST_INDI, CMD_THRUST_PID)
                              + NU + RATE_D + (ACC_REF_Z, ACC_FT_Z) + MOTOR + (VBAT, VBAT_MV))
#: deck/driver log groups the mock's TOC does not list (motors.c ``pwm``, RPM deck ``rpm``,
#: crtp_localization_service.c ``locSrv``)
DECK_LOG_NAMES: tuple[str, ...] = PWM + RPM + LOC_SRV
PARAM_NAMES: tuple[str, ...] = G1 + (G2,) + ACT_DYN + (FILT_CUTOFF,)
