"""Firmware log names of controller signals the simulator plots/evaluates (additive, owned by the
sim part; names checked against cfindi.fw.names in tests/sim/test_firmware_sim.py).

Keys are the thesis-form controller's signal names (cfindi.control.thesis.ThesisINDI.log); values
the firmware-form controller's equivalent log variable (NED/FRD, SI as the firmware logs them).
"""
from __future__ import annotations

SIGNAL_ALIASES: dict[str, str] = {
    "acc_ref_x": "posCtrlIndi.accRef_x",      # m/s^2, NED acceleration reference
    "acc_ref_y": "posCtrlIndi.accRef_y",
    "acc_ref_z": "posCtrlIndi.accRef_z",
    "vel_ref_x": "posCtrlIndi.velRef_x",      # m/s, NED velocity reference
    "vel_ref_y": "posCtrlIndi.velRef_y",
    "vel_ref_z": "posCtrlIndi.velRef_z",
    "pitch_cmd": "posCtrlIndi.cmd_theta",     # rad, attitude command to the inner loop
    "roll_cmd": "posCtrlIndi.cmd_phi",
    "nu_p": "ctrlINDI.ang_accel_ref_p",       # rad/s^2, virtual input of the inner loop
    "nu_q": "ctrlINDI.ang_accel_ref_q",
    "nu_r": "ctrlINDI.ang_accel_ref_r",
}
