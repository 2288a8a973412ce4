"""frames.py helpers added for the link layer: compact stateEstimateZ decoding and setpoint args."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cfindi import frames
from cfindi.link.compact import SUBSTITUTIONS


def test_state_z_round_trips_through_the_compact_substitutions():
    pos_ned = np.array([0.512, -0.25, -0.75])
    vel_ned = np.array([0.1, 0.2, -0.3])
    acc_ned = np.array([0.5, -0.4, 1.2])
    q_ned = np.array([0.05, -0.1, 0.2, 1.0])
    q_ned /= np.linalg.norm(q_ned)
    raw = {}
    raw.update(zip(("stateEstimateZ.x", "stateEstimateZ.y", "stateEstimateZ.z"),
                   frames.ned_pos_to_state_z(pos_ned).tolist()))
    raw.update(zip(("stateEstimateZ.vx", "stateEstimateZ.vy", "stateEstimateZ.vz"),
                   frames.ned_vel_to_state_z(vel_ned).tolist()))
    raw.update(zip(("stateEstimateZ.ax", "stateEstimateZ.ay", "stateEstimateZ.az"),
                   frames.ned_acc_to_state_z(acc_ned).tolist()))
    raw["stateEstimateZ.quat"] = int(frames.quat_compress(frames.quat_ned_to_enu(q_ned)))
    out = {}
    for sub in SUBSTITUTIONS:
        out.update(zip(sub.requested, sub.decode(raw[sub.fetched])))
    pos = frames.enu_to_ned([out["stateEstimate.x"], out["stateEstimate.y"], out["stateEstimate.z"]])
    vel = frames.enu_to_ned([out["stateEstimate.vx"], out["stateEstimate.vy"], out["stateEstimate.vz"]])
    acc = frames.fw_world_acc_to_ned([out["stateEstimate.ax"], out["stateEstimate.ay"], out["stateEstimate.az"]])
    q = frames.quat_enu_to_ned([out[f"stateEstimate.q{c}"] for c in "xyzw"])
    assert np.allclose(pos, pos_ned, atol=1e-3)  # int16 mm truncation
    assert np.allclose(vel, vel_ned, atol=1e-3)
    assert np.allclose(acc, acc_ned, atol=2e-3)
    assert abs(abs(float(q @ q_ned)) - 1.0) < 1e-4  # compressed quaternion resolution


def test_hover_acceleration_reads_zero_in_both_encodings():
    assert frames.state_z_acc_to_fw_g(9810, includes_gravity=True) == pytest.approx(0.0)
    assert np.allclose(frames.fw_world_acc_to_ned([0.0, 0.0, 0.0]), 0.0)
    # 0.1 g upward acceleration -> NED -0.981 m/s^2 on z
    assert frames.fw_world_acc_to_ned([0.0, 0.0, 0.1])[2] == pytest.approx(-0.981)


def test_position_setpoint_arguments():
    x, y, z, yaw = frames.ned_position_setpoint_to_cflib([1.0, 2.0, -0.5], math.radians(30))
    assert (x, y, z) == (1.0, -2.0, 0.5)
    assert yaw == pytest.approx(-30.0)
    assert float(frames.ned_yaw_to_enu(0.3)) == -0.3
