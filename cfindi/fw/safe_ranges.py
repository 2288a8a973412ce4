"""Plausibility ranges of the INDI parameters a ground station may upload, and the parameters
the firmware reads only when the controller is initialised (used by cfindi.params.indi_set)."""
from __future__ import annotations

from cfindi.fw import link_names as N

#: plausibility ranges [lo, hi] (inclusive) of the INDI parameters; the sources are the firmware
#: defaults (fw/names.py) with margins: the physical G1 of a Crazyflie is ~5e-3 (firmware-indi.md
#: 1.4), the inner loop runs at 500 Hz (Nyquist 250 Hz), pq_clamping beyond ~30 deg leaves no
#: thrust margin, and outerLoopActive = 0 has the 2021.06+ degrees-as-radians bug (6.3).
#: g2: the firmware default is 4.3e-5, but the physical value of the cf21 plant (rotor inertia
#: 9.3e-9 kg m^2, hover slope dW/dc ~ 0.027 rad/s per unit, Izz 2.9e-5, Ts 2 ms) is ~0.015 and the
#: identification recovers it (docs/identification.md), so the cap allows 0.05 (3x that).
SAFE_RANGES: dict[str, tuple[float, float]] = {
    "ctrlINDI.thrust_threshold": (0.0, 5000.0),
    "ctrlINDI.bound_ctrl_input": (1000.0, 32767.0),
    "ctrlINDI.g1_p": (1e-4, 0.05), "ctrlINDI.g1_q": (1e-4, 0.05), "ctrlINDI.g1_r": (1e-5, 0.05),
    "ctrlINDI.g2": (0.0, 0.05),
    **{f"ctrlINDI.ref_err_{a}": (0.0, 30.0) for a in "pqr"},
    **{f"ctrlINDI.ref_rate_{a}": (0.0, 100.0) for a in "pqr"},
    **{f"ctrlINDI.act_dyn_{a}": (1e-3, 1.0) for a in "pqr"},
    "ctrlINDI.filt_cutoff": (1.0, 100.0), "ctrlINDI.filt_cutoff_r": (1.0, 100.0),
    "ctrlINDI.outerLoopActive": (1.0, 1.0),
    **{f"posCtrlIndi.K_xi_{a}": (0.0, 5.0) for a in "xyz"},
    **{f"posCtrlIndi.K_dxi_{a}": (0.0, 20.0) for a in "xyz"},
    "posCtrlIndi.pq_clamping": (1.0, 30.0),
    N.CONTROLLER: (N.CONTROLLER_INDI, N.CONTROLLER_INDI),
}
#: parameters read only when the controller is (re)initialised (firmware-indi.md 1.3, 3.1)
INIT_ONLY = ("ctrlINDI.filt_cutoff", "ctrlINDI.filt_cutoff_r")
