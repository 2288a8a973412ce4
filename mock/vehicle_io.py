"""Firmware-named views of the vehicle (log getters) and the mock-only ``sim.*`` group.

All conversions go through :mod:`cfindi.frames` (NED/FRD -> the firmware's ENU/FLU, degrees,
legacy pitch, stateEstimateZ int16, compressed quaternion). Values are computed at most once
per sim step (cached on the step counter).

``sim.*`` (firmware world ENU, like stateEstimate):
  logs  sim.x/y/z [m], sim.vx/vy/vz [m/s], sim.roll/pitch/yaw [deg, legacy pitch],
        sim.rateRoll/ratePitch/rateYaw [deg/s, FLU like gyro.*], sim.w1..w4 [rad/s rotor speeds],
        sim.t [s], sim.current [A], sim.vbatTerm [V], sim.mass [kg incl. added], sim.lag [ms],
        sim.nearest / sim.minSep [m, shared world: true distance to the nearest other vehicle,
        true minimum separation of any pair so far; -1 when alone] (mock/world.py)
  params (read/write) sim.addMass [kg], sim.windX/Y/Z [m/s], sim.forceX/Y/Z [N],
        sim.gustX/Y/Z [m/s amplitude], sim.gustDur [s], sim.gustGo (u8: 1 starts a 1-cos gust,
        reads 0 when over), sim.lossIn/lossOut/dupIn/dupOut [0..1], sim.latencyMs/jitterMs
        [ms], sim.silentMs (u16: link silent for that long, starting after the reply),
        sim.reboot (u8: 1 = vehicle/supervisor/planner reset, link and params kept).
"""
from __future__ import annotations

import math

import numpy as np

from cfindi import frames
from cfindi.dynamics.rotations import quat_to_euler
from cfindi.fw.toc import ParamSpec

_SIM_LOGS = ("x y z vx vy vz roll pitch yaw rateRoll ratePitch rateYaw w1 w2 w3 w4 t current "
             "vbatTerm mass lag nearest minSep").split()
_SIM_FLOAT_PARAMS = ("addMass windX windY windZ forceX forceY forceZ gustX gustY gustZ gustDur "
                     "lossIn lossOut dupIn dupOut latencyMs jitterMs").split()
#: source of the sim.* params: the mock's own group (defaults: no disturbance, 1 s gust)
SRC_SIM = "cfindi mock sim.* group (mock/vehicle_io.py docstring)"
_FAULT_MAP = {"lossIn": "loss_in", "lossOut": "loss_out", "dupIn": "dup_in", "dupOut": "dup_out",
              "latencyMs": "latency_ms", "jitterMs": "jitter_ms"}


class VehicleIO:
    """Getters by firmware name and the sim.* disturbance state."""

    def __init__(self, vehicle) -> None:
        self.v = vehicle
        self._k = -1
        self._c: dict[str, float] = {}
        self.added_mass = 0.0
        self.wind_ned = np.zeros(3)
        self.force_ned = np.zeros(3)
        self.gust_ned = np.zeros(3)
        self.gust_t0, self.gust_until = 0.0, -1.0  #: [s] sim time; until < 0: no gust
        self.store = None

    # -- disturbance vector -------------------------------------------------------------------
    def reset_gust(self) -> None:
        self.gust_t0, self.gust_until = 0.0, -1.0

    def start_gust(self, t: float, duration: float) -> None:
        """A 1-cos gust of amplitude ``gust_ned`` [m/s] from ``t`` for ``duration`` [s]."""
        self.gust_t0, self.gust_until = t, t + max(1e-3, duration)

    def disturbance_into(self, d: np.ndarray, t: float) -> None:
        """Write the plant's disturbance row ``d`` (force NED [N], added mass [kg], wind NED
        [m/s] plus the running gust) at sim time ``t`` [s]; a gust that ended clears sim.gustGo."""
        d[0:3] = self.force_ned
        d[6] = self.added_mass
        d[7:10] = self.wind_ned
        if t < self.gust_until:
            ph = 2.0 * math.pi * (t - self.gust_t0) / max(1e-3, self.gust_until - self.gust_t0)
            d[7:10] += 0.5 * self.gust_ned * (1.0 - math.cos(ph))
        elif self.gust_until > 0:
            self.gust_until = -1.0
            self.gust_finished()

    # -- cached firmware view ---------------------------------------------------------------
    def _fw(self) -> dict[str, float]:
        v = self.v
        if v.k == self._k:
            return self._c
        self._k = v.k
        s, x = v.sensed, v.x[0]
        c: dict[str, float] = {}
        pos, vel = frames.ned_to_enu(s.pos), frames.ned_to_enu(s.vel)
        acc_ned = _kin_acc(s.quat, s.acc, v.vp.gravity)
        acc_enu = frames.ned_to_enu(acc_ned) / 9.81
        r, p, y = frames.ned_to_fw_attitude(quat_to_euler(s.quat))
        q_enu = frames.quat_ned_to_enu(s.quat)
        gyro = frames.frd_to_gyro_fw(s.gyro)
        accb = frames.frd_to_acc_fw(s.acc)
        for i, a in enumerate("xyz"):
            c["stateEstimate." + a] = pos[i]
            c["stateEstimate.v" + a] = vel[i]
            c["stateEstimate.a" + a] = acc_enu[i]
            c["gyro." + a] = gyro[i]
            c["acc." + a] = accb[i]
        for k, val in zip(("roll", "pitch", "yaw"), (r, p, y)):
            c["stateEstimate." + k] = c["stabilizer." + k] = float(val)
        for i, a in enumerate(("qx", "qy", "qz", "qw")):
            c["stateEstimate." + a] = q_enu[i]
        zp = frames.ned_pos_to_state_z(s.pos)
        zv = frames.ned_vel_to_state_z(s.vel)
        za = frames.ned_acc_to_state_z(acc_ned)
        zr = frames.frd_rates_to_state_z(s.gyro)
        for i, a in enumerate("xyz"):
            c["stateEstimateZ." + a] = int(zp[i])
            c["stateEstimateZ.v" + a] = int(zv[i])
            c["stateEstimateZ.a" + a] = int(za[i])
        c["stateEstimateZ.quat"] = int(frames.quat_compress(q_enu))
        for i, a in enumerate(("rateRoll", "ratePitch", "rateYaw")):
            c["stateEstimateZ." + a] = int(zr[i])
        # ground truth
        tp, tv = frames.ned_to_enu(x[0:3]), frames.ned_to_enu(x[3:6])
        tr, tpi, ty = frames.ned_to_fw_attitude(quat_to_euler(x[6:10]))
        tg = frames.frd_to_gyro_fw(x[10:13])
        for i, a in enumerate("xyz"):
            c["sim." + a] = tp[i]
            c["sim.v" + a] = tv[i]
        c["sim.roll"], c["sim.pitch"], c["sim.yaw"] = float(tr), float(tpi), float(ty)
        c["sim.rateRoll"], c["sim.ratePitch"], c["sim.rateYaw"] = (float(g) for g in tg)
        for i in range(4):
            c[f"sim.w{i + 1}"] = float(x[13 + i])
        # ToF range along the body z axis to a flat floor [mm] (flow deck VL53L1x)
        tilt = math.cos(math.radians(float(r))) * math.cos(math.radians(float(p)))
        c["range.zrange"] = max(0.0, 1000.0 * float(-s.pos[2]) / max(0.3, tilt))
        self._c = c
        return c

    def yaw_enu_rad(self) -> float:
        return math.radians(self._fw()["stateEstimate.yaw"])

    def acc_g(self) -> tuple[float, float, float]:
        """Accelerometer [g, body FLU: +1 on z at rest] for the tumble check."""
        a = self.v.sensed.acc
        return a[0] / 9.81, -a[1] / 9.81, -a[2] / 9.81

    def getter(self, name: str):
        """Getter for a general-TOC log name (see cfindi.fw.toc.LOG_VARS)."""
        v = self.v
        direct = {
            "stabilizer.thrust": lambda: v.controller.thrust if v.controller else 0.0,
            "pm.vbat": lambda: v.battery.v_sensed,
            "pm.vbatMV": lambda: int(v.battery.v_sensed * 1000),
            "pm.state": self._pm_state,
            "pm.batteryLevel": v.battery.level_percent,
            "sys.canfly": lambda: int(v.supervisor.can_fly),
            "sys.isFlying": lambda: int(v.supervisor.flying_state),
            "sys.isTumbled": lambda: int(v.supervisor.tumbled and v.supervisor.tumble_check),
            "supervisor.info": v.supervisor_bitfield,
            "kalman.varPX": lambda: (v.opt.noise * 5e-3) ** 2 + 1e-7,
            "kalman.varPY": lambda: (v.opt.noise * 5e-3) ** 2 + 1e-7,
            "kalman.varPZ": lambda: (v.opt.noise * 2e-3) ** 2 + 1e-7,
            "kalman.stateX": lambda: self._fw()["stateEstimate.x"],
            "kalman.stateY": lambda: self._fw()["stateEstimate.y"],
            "kalman.stateZ": lambda: self._fw()["stateEstimate.z"],
        }
        if name in direct:
            return direct[name]
        group, _, var = name.partition(".")
        if group == "motor":
            i = int(var[1]) - 1
            if var.endswith("req"):
                return lambda: v.motor_req[i]
            return lambda: v.pwm[i]
        if group == "controller":
            if var == "ctr_yaw":  # stabilizer.c: control.yaw of the active controller
                return lambda: v.controller.output("cmd_yaw") if v.controller else 0
            return lambda: v.pid_log(var)
        if group == "ctrltarget":
            return lambda: _target(v.active_setpoint, var)
        if name == "stabilizer.intToOut":
            # the mock samples and commands in one step: no interrupt-to-output latency
            return lambda: 0
        if name == "supervisor.accNorm":
            return lambda: math.sqrt(sum(a * a for a in self.acc_g()))
        if name == "sys.testLogParam":  # int8 view of the u8 param, as the firmware's log
            return lambda: _int8(self.store.get("system.testLogParam")) if self.store else 0
        if name in ("pm.extVbat", "pm.extVbatMV", "pm.extCurr", "pm.chargeCurrent"):
            return lambda: 0  # no external voltage/current sensing deck, not charging
        return lambda: self._fw()[name]

    def _pm_state(self) -> int:
        vb = self.v.battery.v_sensed
        if self.store is not None and vb < self.store.get("pm.criticalLowVoltage"):
            return 4
        if self.store is not None and vb < self.store.get("pm.lowVoltage"):
            return 3
        return 0

    # -- sim.* group --------------------------------------------------------------------------
    def extra_log_vars(self):
        out = []
        for n in _SIM_LOGS:
            name = "sim." + n
            if n == "t":
                g = lambda: self.v.k * 1e-3  # noqa: E731
            elif n == "current":
                g = lambda: self.v.battery.current  # noqa: E731
            elif n == "vbatTerm":
                g = lambda: self.v.battery.v_term  # noqa: E731
            elif n == "mass":
                g = lambda: self.v.vp.mass + self.added_mass  # noqa: E731
            elif n == "lag":
                g = self._lag_ms
            elif n == "nearest":  # shared world: true distance to the nearest other vehicle
                g = lambda: self.v.nearest if math.isfinite(self.v.nearest) else -1.0  # noqa: E731
            elif n == "minSep":  # shared world: true minimum separation of any pair so far
                g = self._min_sep
            else:
                g = (lambda nm: lambda: self._fw()[nm])(name)
            out.append((name, "float", g))
        return out

    def _min_sep(self) -> float:
        w = self.v.world
        d = math.inf if w is None else w.min_separation.distance
        return d if math.isfinite(d) else -1.0

    def _lag_ms(self) -> float:
        srv = getattr(self.v, "server", None)
        return 0.0 if srv is None else srv.clock.lag(__import__("time").perf_counter()) * 1e3

    def extra_params(self) -> tuple[ParamSpec, ...]:
        """The sim.* params (after the firmware's in the TOC)."""
        return (*(ParamSpec("sim." + n, "float", 1.0 if n == "gustDur" else 0.0, source=SRC_SIM)
                  for n in _SIM_FLOAT_PARAMS),
                ParamSpec("sim.gustGo", "uint8_t", 0, source=SRC_SIM),
                ParamSpec("sim.silentMs", "uint16_t", 0, source=SRC_SIM),
                ParamSpec("sim.reboot", "uint8_t", 0, source=SRC_SIM))

    def bind(self, store) -> None:
        self.store = store
        v = self.v
        for n in ("windX", "windY", "windZ"):
            store.on_change("sim." + n, lambda e: self._vec("wind", self.wind_ned))
        for n in ("forceX", "forceY", "forceZ"):
            store.on_change("sim." + n, lambda e: self._vec("force", self.force_ned))
        for n in ("gustX", "gustY", "gustZ"):
            store.on_change("sim." + n, lambda e: self._vec("gust", self.gust_ned))
        store.on_change("sim.addMass", self._mass)
        store.on_change("sim.gustGo", lambda e: e.value and v.start_gust(
            store.get("sim.gustDur")))
        for pname, fname in _FAULT_MAP.items():
            store.on_change("sim." + pname, lambda e, f=fname: v.link_actions.append(
                lambda: v.faults.update(**{f: min(1.0, max(0.0, e.value)) if f[:4] in (
                    "loss", "dup_") else max(0.0, e.value)})))
        store.on_change("sim.silentMs", lambda e: v.link_actions.append(
            lambda: v.faults.go_silent(e.value / 1e3)))
        store.on_change("sim.reboot", lambda e: e.value and v.pending.append(self._reboot))
        store.on_change("stabilizer.controller", lambda e: v.request_controller(int(e.value)))
        store.on_change("stabilizer.stop", lambda e: e.value and v.supervisor.emergency_stop())
        store.on_change("supervisor.tmblChckEn",
                        lambda e: setattr(v.supervisor, "tumble_check", bool(e.value)))
        store.on_change("supervisor.landedTimeout",
                        lambda e: setattr(v.supervisor, "landed_timeout_ms", float(e.value)))
        store.on_change("supervisor.prefltTimeout",
                        lambda e: setattr(v.supervisor, "preflight_timeout_ms", float(e.value)))
        store.on_change("kalman.resetEstimation", self._reset_estimation)
        store.on_change("hlCommander.vtoff", lambda e: setattr(v.hl, "v_takeoff", float(e.value)))
        store.on_change("hlCommander.vland", lambda e: setattr(v.hl, "v_land", float(e.value)))
        store.on_change("supervisor.infdmp", self._infodump)

    def _infodump(self, e) -> None:
        if e.value:
            e.value = 0
            sup = self.v.supervisor
            self.v.console(f"SUP: state {sup.state.name} armed {int(sup.armed)} "
                           f"tumbled {int(sup.tumbled)}\n")

    def _reboot(self) -> None:
        self.store.entry("sim.reboot").value = 0
        self.v.reboot()
        self.v.push_param("sim.reboot")

    def _reset_estimation(self, e) -> None:
        if e.value:
            e.value = 0  # fw clears the flag after resetting (no notification)

    def gust_finished(self) -> None:
        if self.store is not None:
            self.store.entry("sim.gustGo").value = 0
            self.v.push_param("sim.gustGo")

    def _vec(self, kind: str, target: np.ndarray) -> None:
        p = self.store
        enu = [p.get(f"sim.{kind}{a}") for a in "XYZ"]
        if all(math.isfinite(a) for a in enu):
            target[:] = frames.enu_to_ned(enu)

    def _mass(self, e) -> None:
        m = float(e.value)
        self.added_mass = m if math.isfinite(m) and 0.0 <= m <= 1.0 else 0.0


def _kin_acc(quat: np.ndarray, f_frd: np.ndarray, g: float) -> np.ndarray:
    """Kinematic acceleration NED = R f + g e_z."""
    qx, qy, qz, qw = quat
    f = f_frd
    R = np.array([[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
                  [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
                  [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]])
    a = R @ f
    a[2] += g
    return a


def _int8(value: float) -> int:
    v = int(value) & 0xFF
    return v - 256 if v > 127 else v


def _target(sp, var: str) -> float:
    """fw stabilizer.c ctrltarget.*: position, velocity, acceleration, attitude.roll/pitch,
    attitudeRate.yaw, thrust and the modes of the setpoint the controller sees."""
    if sp is None:
        return 0.0
    if var.startswith("mode_"):
        return 0 if var == "mode_quat" else int(getattr(sp, var))
    if var == "thrust":
        return sp.thrust
    idx = {"x": 0, "y": 1, "z": 2}
    if var in idx:
        return sp.position[idx[var]]
    if var[0] == "v":
        return sp.velocity[idx[var[1]]]
    if var[0] == "a":
        return sp.acceleration[idx[var[1]]]
    return {"roll": sp.attitude[0], "pitch": sp.attitude[1], "yaw": sp.attitude_rate[2]}[var]

