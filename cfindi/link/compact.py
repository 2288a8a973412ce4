"""Compact ``stateEstimateZ.*`` substitutes for the float ``stateEstimate.*`` log variables.

Each substitution decodes the compact value back into the float variable's firmware unit
(m, m/s, g, quaternion) with the conversions of :mod:`cfindi.frames`, so a subscriber gets
``stateEstimate.x`` in metres whether it travelled as a float or as int16 millimetres.
Names come from :mod:`cfindi.fw.link_names`.
"""
from __future__ import annotations

from cfindi import frames
from cfindi.fw import link_names as N
from cfindi.link.planner import Substitution


def _length(v: float) -> tuple[float, ...]:
    return (float(frames.state_z_mm_to_m(v)),)


def _acc(v: float) -> tuple[float, ...]:
    return (float(frames.state_z_acc_to_fw_g(v)),)


def _acc_z(v: float) -> tuple[float, ...]:
    return (float(frames.state_z_acc_to_fw_g(v, includes_gravity=True)),)


def _quat(v: float) -> tuple[float, ...]:
    q = frames.quat_decompress(int(v))
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


SUBSTITUTIONS: tuple[Substitution, ...] = (
    *(Substitution((f, ), z, _length) for f, z in zip(N.POS + N.VEL, N.POS_Z + N.VEL_Z)),
    Substitution((N.ACC[0],), N.ACC_Z[0], _acc),
    Substitution((N.ACC[1],), N.ACC_Z[1], _acc),
    Substitution((N.ACC[2],), N.ACC_Z[2], _acc_z),
    Substitution(N.QUAT, N.QUAT_Z, _quat),
)
