"""The vehicle behind the mock: the plant (:mod:`cfindi.dynamics`) at 1 kHz with the firmware's loop.

Per 1 kHz step (fw ``stabilizer.c`` order): sensors (gyro 80 Hz / accel 30 Hz lpf2p on the
plant's specific force and rates + BMI088-like noise) -> estimate (truth + flow-deck-like
Gauss-Markov errors) -> high-level commander (100 Hz) -> supervisor (watchdog, arming, tumble,
emergency stop) -> controller (the firmware-form INDI/PID of :mod:`cfindi.fw` through
:mod:`cfindi.mock.ctrl_adapters`; they count the stabilizer tick for their 500 Hz sub-rate) -> PWM
-> rotor-speed command (``pwm_to_rotor_speed`` at the battery voltage) -> plant step (RK4,
1 ms) -> battery. A controller exception never skips the plant step.
Internally SI, NED/FRD; firmware-unit views are in :mod:`cfindi.mock.vehicle_io`.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cfindi import frames
from cfindi.dynamics import actuators
from cfindi.dynamics.plant import PlantStepper
from cfindi.dynamics.rotations import quat_to_euler
from cfindi.dynamics.sensors import SensorConfig
from cfindi.dynamics.state import NDIST, NX
from cfindi.fw.link_names import RPYT_THRUST_MAX, RPYT_THRUST_MIN
from cfindi.fw.toc import CONTROLLER_PID, FLOW_DECK_PARAM
from cfindi.params.vehicle import load_vehicle
from cfindi.mock.battery import Battery
from cfindi.mock.clock import SIM_DT
from cfindi.mock.faults import Faults
from cfindi.mock.ctrl_adapters import indi_log_vars, indi_params, make_controller
from cfindi.mock.hlcommander import HighLevelCommander
from cfindi.mock.imu import EstimateNoise, Lpf2p, Sensed, WhiteNoise, small_rotation
from cfindi.mock.setpoint import (
    ABS, PRIORITY_CRTP, PRIORITY_DISABLE, PRIORITY_HIGHLEVEL, VELOCITY, Commander,
    Setpoint,
)
from cfindi.mock.supervisor import Supervisor, level_out
from cfindi.mock.vehicle_io import VehicleIO

SUPERVISOR_DIV = 40  # 1 kHz / 25 Hz (fw supervisor rate)


@dataclass
class VehicleOptions:
    """Per-instance vehicle options."""

    vehicle: str = "cf21"  #: name in cfindi/params/data/vehicles.toml
    seed: int = 0
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)  #: initial position, firmware world ENU [m]
    controller: int = 0  #: boot value of stabilizer.controller (0 = auto, 1 PID, 3 INDI)
    noise: float = 1.0  #: scale of every sensor/estimate noise (0 = ideal)
    require_arming: bool = False  #: CONFIG_MOTORS_REQUIRE_ARMING (CF2.1 default: n)
    battery_soc: float = 1.0
    flow_deck: bool = True  #: a Flow deck v2 is fitted (deck.bcFlow2 = 1), as the thesis flew
    name: str = field(default="cf")
    usdlog: str | None = None  #: record the flight as a µSD-deck log here (mock/usdlog_writer.py)
    usdlog_preset: str = "brushed-cf21-rpm"  #: variable list (cfindi.logs.usdwriter.PRESETS)
    #: a µSD deck whose card is this folder: deck.bcUSD = 1, ``usd.logging`` 1 starts a new
    #: file ``logNN`` there, 0 closes it (mock/usdlog_writer.py MockUsdDeck)
    usd_dir: str | None = None



class Vehicle:
    """Plant + firmware loop; every public method runs on the server loop thread."""

    def __init__(self, options: VehicleOptions, now_ms: Callable[[], float],
                 console: Callable[[str], None] | None = None) -> None:
        self.opt = options
        self.now_ms = now_ms
        self.console = console or (lambda s: None)
        self.vp = load_vehicle(options.vehicle)
        self.params = None  # ParamStore, bound later
        self.memory = bytearray()
        self.faults = Faults()  # replaced by the server's (shared with the link)
        self.stepper = PlantStepper(self.vp, 1, SIM_DT)
        self.commander = Commander()
        self.hl = HighLevelCommander()
        self.commander.on_crtp = self.hl.stop  # fw PR #1298: stop (null setpoints), not disable
        self.supervisor = Supervisor(options.require_arming)
        self.supervisor.console = self.console
        self.io = VehicleIO(self)
        self.controller = None
        self.controller_kind = 0
        self._adapters: dict = {}  #: controller kind -> adapter (static state while powered)
        self._want_controller = options.controller
        self.pending: list[Callable[[], None]] = []  # run at the next step (fw: next iteration)
        self.link_actions: list[Callable[[], None]] = []  # run after the reply has been sent
        self.active_setpoint = Setpoint()
        self.server = None
        self.world = None  #: a shared :class:`cfindi.mock.world.World` (several vehicles), or None
        self.world_index = 0
        self.nearest = math.inf  #: true distance to the nearest other vehicle of the world [m]
        self.push_param: Callable[[str], None] = lambda name: None  # set by the core
        self.reboot()
        self.usd = None
        if options.usdlog:
            from cfindi.mock.usdlog_writer import MockUsdRecorder

            self.usd = MockUsdRecorder(self, options.usdlog, options.usdlog_preset)
        self.usd_deck = None
        if options.usd_dir:
            from cfindi.mock.usdlog_writer import MockUsdDeck

            self.usd_deck = MockUsdDeck(self, options.usd_dir, options.usdlog_preset)

    # -- TOC contributions ------------------------------------------------------------------
    def getter(self, name: str):
        return self.io.getter(name)

    def extra_log_vars(self):
        return indi_log_vars(self) + self.io.extra_log_vars()

    def extra_params(self):
        usd = () if self.usd_deck is None else tuple(self.usd_deck.params())
        return (*indi_params(), *self.io.extra_params(), *usd)

    def pid_log(self, var: str) -> float:
        """``controller.<var>`` of controller_pid.c: the PID's static variables (0 until the
        PID has run since power-on; frozen while another controller flies)."""
        pid = self._adapters.get(CONTROLLER_PID)
        return 0.0 if pid is None else pid.controller_log(var)

    # -- lifecycle --------------------------------------------------------------------------
    def reboot(self) -> None:
        """Vehicle at rest at the start position; supervisor, planner, filters reset."""
        self.rng = np.random.default_rng(self.opt.seed)
        self.x = np.zeros((1, NX))
        self.x[0, 0:3] = frames.enu_to_ned(self.opt.start)
        self.x[0, 9] = 1.0
        self.u = np.zeros((1, 4))
        self.d = np.zeros((1, NDIST))
        self.sf = np.array([0.0, 0.0, -self.vp.gravity])
        self.pwm = [0, 0, 0, 0]
        self.motor_req = [0, 0, 0, 0]
        self.k = 0
        sc = SensorConfig.crazyflie().scaled(self.opt.noise)
        self.white = WhiteNoise(self.rng, sc.gyro_std, sc.accel_std)
        self.est_noise = EstimateNoise(self.rng, SIM_DT, sc.pos_std, sc.vel_std, sc.att_std)
        self.gyro_lpf = Lpf2p(1000.0, 80.0)
        self.acc_lpf = Lpf2p(1000.0, 30.0)
        self.gyro_lpf.reset((0.0, 0.0, 0.0))
        self.acc_lpf.reset((0.0, 0.0, -self.vp.gravity))
        self.sensed = Sensed(self.vp.gravity)
        self.acc_ned = np.zeros(3)
        self.battery = Battery(self.opt.battery_soc)
        self.commander.reset()
        self.hl.disable()
        self.supervisor.reset()
        self.sup_mode = "off"
        self.rpyt_locked = True
        self.extpos: tuple | None = None
        self.io.reset_gust()
        self._sense(self.sf)
        for adapter in self._adapters.values():  # power-on: every controller's state zero
            adapter.reset()

    def bind_params(self, store) -> None:
        """Hook firmware params (controller select, stop, ...) and the sim.* group."""
        self.params = store
        self.io.bind(store)
        if self.opt.flow_deck:  # deck flags are read-only: set at boot by the deck driver
            store.entry(FLOW_DECK_PARAM).value = 1
        if self.usd_deck is not None:
            self.usd_deck.bind(store)
        if int(store.get("stabilizer.estimator")) == 0:  # fw: auto -> the Kalman filter (2)
            store.entry("stabilizer.estimator").value = 2  # with a flow deck, silently
        if self._want_controller:
            store.set("stabilizer.controller", self._want_controller)
        self._select_controller(int(store.get("stabilizer.controller")))

    def _select_controller(self, value: int) -> None:
        """fw controllerInit(): switching runs the new controller's init with the current
        params. Each controller's static state lives as long as the vehicle is powered (one
        adapter per kind, kept across switches); the stabilizer tick (``self.k``) keeps
        counting and the supply-voltage filter carries over."""
        ctrl, kind = make_controller(value, self, self._adapters)
        if ctrl is not self.controller:
            vbat_f = self.controller.vbat_f if self.controller is not None else ctrl.vbat_f
            ctrl.switch_init(vbat_f)
        self.controller, self.controller_kind = ctrl, kind
        if self.params is not None and int(self.params.get("stabilizer.controller")) != kind:
            self.params.entry("stabilizer.controller").value = kind  # fw: no notification

    def request_controller(self, value: int) -> None:
        # fw: the next stabilizer iteration compares the param with the active controller
        if self._apply_controller_param not in self.pending:
            self.pending.append(self._apply_controller_param)

    def _apply_controller_param(self) -> None:
        value = int(self.params.get("stabilizer.controller"))
        if value != self.controller_kind:
            self._select_controller(value)

    # -- commands from the services ---------------------------------------------------------
    def crtp_setpoint(self, sp: Setpoint) -> None:
        self.commander.set(sp, PRIORITY_CRTP, self.now_ms())

    def rpyt(self, roll: float, pitch: float, yawrate: float, thrust: int) -> None:
        """Legacy RPYT (fw crtp_commander_rpyt.c): while the commander priority is DISABLE
        (boot, notify-stop) the thrust is locked at 0 until a packet with thrust exactly 0;
        thrust < 1000 -> 0, cap 60000; flightmode.althold/poshold/posSet/yawMode/stabMode*."""
        if self.commander.priority == PRIORITY_DISABLE:
            self.rpyt_locked = True
        if thrust == 0:
            self.rpyt_locked = False
        p = self.params.get
        sp = Setpoint(source="rpyt")
        sp.thrust = 0.0 if self.rpyt_locked or thrust < RPYT_THRUST_MIN else float(
            min(thrust, RPYT_THRUST_MAX))
        pos_set = bool(p("flightmode.posSet")) and thrust != 0
        if p("flightmode.althold"):
            sp.thrust = 0.0
            sp.mode_z = VELOCITY
            sp.velocity[2] = (thrust - 32767.0) / 32767.0
        if p("flightmode.poshold"):
            sp.mode_x = sp.mode_y = VELOCITY
            sp.velocity[0], sp.velocity[1] = pitch / 30.0, roll / 30.0
        elif pos_set:
            sp.mode_x = sp.mode_y = sp.mode_z = ABS
            sp.position = [-pitch, roll, thrust / 1000.0]
            sp.mode_yaw = ABS
            sp.attitude[2] = yawrate
            sp.thrust = 0.0
        else:
            if p("flightmode.stabModeRoll"):
                sp.mode_roll, sp.attitude[0] = ABS, roll
            else:
                sp.mode_roll, sp.attitude_rate[0] = VELOCITY, roll
            if p("flightmode.stabModePitch"):
                sp.mode_pitch, sp.attitude[1] = ABS, pitch
            else:
                sp.mode_pitch, sp.attitude_rate[1] = VELOCITY, pitch
        if not pos_set:
            # yaw rate: sign flipped into the ENU rate setpoint (crtp-protocol.md / fw 2026.08)
            sp.attitude_rate[2] = -yawrate
            sp.mode_yaw = VELOCITY
            if p("flightmode.yawMode") == 1:  # PLUSMODE: rotate roll/pitch by 45 deg
                c, s_ = math.cos(math.pi / 4), math.sin(math.pi / 4)
                r0, p0 = sp.attitude[0], sp.attitude[1]
                sp.attitude[0], sp.attitude[1] = r0 * c - p0 * s_, p0 * c + r0 * s_
        self.commander.set(sp, PRIORITY_CRTP, self.now_ms())

    def notify_setpoint_stop(self, remain_valid_ms: int) -> None:
        """fw commanderRelaxPriority (meta notify-setpoint-stop): tell the planner the current
        state and lower the priority so its setpoints are accepted again. ``remain_valid_ms`` is
        ignored since the push-based HL commander (fw PR #903); the watchdog is not fed."""
        self._tell_hl()
        self.commander.relax()

    def _tell_hl(self) -> None:
        s = self.sensed
        yaw_ned = float(quat_to_euler(s.quat)[2])
        self.hl.tell_state(list(frames.ned_to_enu(s.pos)), list(frames.ned_to_enu(s.vel)),
                           float(frames.ned_yaw_to_enu(yaw_ned)))

    def hl_takeoff_land(self, takeoff: bool, height: float, yaw: float | None, duration: float,
                        velocity: float | None, relative: bool) -> int:
        if not self.hl.active:
            self._tell_hl()
        t = self.now_ms() / 1e3
        fn = self.hl.takeoff if takeoff else self.hl.land
        return fn(height, yaw, duration, t, velocity, relative)

    def hl_go_to(self, x: float, y: float, z: float, yaw: float, duration: float,
                 relative: bool, linear: bool = False) -> int:
        return self.hl.go_to(x, y, z, yaw, duration, relative, self.now_ms() / 1e3, linear)

    def hl_start_trajectory(self, traj_id: int, ts: float, relative: bool, rev: bool) -> int:
        return self.hl.start_trajectory(traj_id, ts, relative, rev, bytes(self.memory),
                                        self.now_ms() / 1e3)

    def hl_stop(self) -> int:
        """fw STOP: the planner stops; its next tick publishes a null setpoint (motors off)."""
        self.hl.stop()
        return 0

    def external_position(self, xyz, quat) -> None:
        self.extpos = (tuple(xyz), None if quat is None else tuple(quat), self.now_ms())

    def supervisor_bitfield(self) -> int:
        return self.supervisor.bitfield(self.hl.active, self.hl.finished, self.hl.disabled)

    # -- the 1 kHz loop ---------------------------------------------------------------------
    def step(self) -> None:
        if self.pending:
            todo, self.pending = self.pending, []
            for fn in todo:
                fn()
        self.k += 1
        now = self.now_ms()
        if self.k % 10 == 0:  # fw RATE_HL_COMMANDER = 100 Hz
            self._hl_tick(now)
        sup = self.supervisor
        sp = self.commander.setpoint
        if self.k % SUPERVISOR_DIV == 0:  # fw supervisor: 25 Hz
            above_idle = max(self.pwm) > int(self.params.get("powerDist.idleThrust"))
            self.sup_mode = sup.update(float(SUPERVISOR_DIV), self.io.acc_g(), above_idle,
                                       self.commander.age_ms(now), sp.is_null, now)
        mode = self.sup_mode
        if mode == "off":
            sp = _NULL
        elif mode == "level":
            sp = level_out(sp)
        self.active_setpoint = sp
        fault: Exception | None = None
        if self.controller is not None:
            try:
                self.pwm, self.motor_req = self.controller.step(sp, self.sensed, self.k)
            except Exception as exc:  # noqa: BLE001 - re-raised after the physics step
                fault = exc  # the plant must never skip a step: last motor command held
        if mode == "off":
            self.pwm = [0, 0, 0, 0]
        if self.params.get("motorPowerSet.enable"):
            self.pwm = [int(self.params.get(f"motorPowerSet.m{i}")) for i in range(1, 5)]
        # rotor-speed command of PWM x battery terminal voltage; refreshed at 500 Hz (when the
        # controller output changes) and whenever the motors are cut; the rotor lag (tens of
        # ms) dominates the 1 ms hold
        if self.k % 2 == 0 or mode == "off":
            self.u[0, :] = actuators.pwm_to_rotor_speed(np.asarray(self.pwm, float), self.vp,
                                                        max(self.battery.v_term, 0.5))
            if self.vp.motor_scale != (1.0, 1.0, 1.0, 1.0):  # a weak motor: thrust x scale
                self.u[0, :] *= np.sqrt(self.vp.motor_scale)
        self.io.disturbance_into(self.d[0], now / 1e3)
        sf = self.stepper.advance(self.x, self.u, self.d)
        if self.world is not None:
            self.nearest = self.world.update(self.world_index, self.x[0, 0:3], now / 1e3)
        vp, w = self.vp, self.x[0, 13:17].tolist()
        self.battery.step([vp.thrust_lin * wi + vp.thrust_quad * wi * wi for wi in w], SIM_DT)
        self._sense(sf[0])
        if self.usd is not None:
            self.usd.tick()
        if self.usd_deck is not None:
            self.usd_deck.tick()
        if fault is not None:
            raise fault  # recorded by the server loop, which keeps stepping

    def _hl_tick(self, now: float) -> None:
        """fw crtpCommanderHighLevelGetSetpoint: follow the estimate while disabled/stopped
        (null setpoints while stopped), else publish the plan's setpoint."""
        hl = self.hl
        if not hl.active:
            self._tell_hl()
            if hl.stopped:
                self.commander.set(Setpoint(source="hl-stopped"), PRIORITY_HIGHLEVEL, now)
            return
        res = hl.evaluate(now / 1e3)
        if res is None:
            return
        ev, landed = res
        if landed:  # the landing finished: the planner stopped (motors off)
            self.commander.set(Setpoint(source="hl-stopped"), PRIORITY_HIGHLEVEL, now)
            return
        sp = Setpoint(source="hl")
        sp.mode_x = sp.mode_y = sp.mode_z = ABS
        sp.position = [float(ev[0, 0]), float(ev[1, 0]), float(ev[2, 0])]
        sp.velocity = [float(ev[0, 1]), float(ev[1, 1]), float(ev[2, 1])]
        sp.acceleration = [float(ev[0, 2]), float(ev[1, 2]), float(ev[2, 2])]
        sp.mode_yaw = ABS
        sp.attitude[2] = math.degrees(float(ev[3, 0]))
        sp.attitude_rate[2] = math.degrees(float(ev[3, 1]))
        self.commander.set(sp, PRIORITY_HIGHLEVEL, now)

    def start_gust(self, duration: float) -> None:
        """Start a 1-cos gust of ``duration`` [s] now (``sim.gustGo``)."""
        self.io.start_gust(self.now_ms() / 1e3, duration)

    def _sense(self, sf: np.ndarray) -> None:
        """IMU + estimate from the true state (and the specific force of the last step)."""
        x = self.x[0]
        n = self.white.step()
        g = self.gyro_lpf.apply(x[10] + n[0], x[11] + n[1], x[12] + n[2])
        a = self.acc_lpf.apply(sf[0] + n[3], sf[1] + n[4], sf[2] + n[5])
        s = self.sensed
        s.gyro[:] = g
        s.acc[:] = a
        e = self.est_noise.step()
        s.pos[:] = x[0:3] + e[0:3]
        s.vel[:] = x[3:6] + e[3:6]
        s.quat[:] = small_rotation(x[6:10], e[6:9])
        s.vbat = self.battery.v_sensed
        self.sf = sf


_NULL = Setpoint(source="null")
