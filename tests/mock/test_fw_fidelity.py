"""The mock behaves as the firmware where a careless model would not (issue items 4 and 5).

* a poisoned INDI parameter written through cflib in flight: the firmware computes inf and
  clamps to ±bound_ctrl_input; the mock must do the same and never skip physics;
* a controller switch in flight runs only controllerINDIInit (ν, u_act, u_in, filters, position
  PID) and the stabilizer tick keeps counting.
"""
from __future__ import annotations

import pytest

from cfindi.fw import indi_layout as L
from tests.mock.conftest import set_and_wait


def _hover(mock_factory, cflib_connect, seed: int = 5):
    m = mock_factory(speed="stepped", seed=seed, controller=3)
    cf = cflib_connect(m)
    for _ in range(60):  # 3 s of position setpoints at 20 Hz: hover at 0.5 m
        cf.commander.send_position_setpoint(0.0, 0.0, 0.5, 0.0)
        m.advance(0.05)
    assert m.read(lambda v: v.io._fw()["sim.z"]) == pytest.approx(0.5, abs=0.05)
    return m, cf


def _set(m, cf, name: str, value: float) -> None:
    set_and_wait(cf, m, name, value)  # on board before the clock moves on (not stepped meanwhile)
    if name == "stabilizer.controller":  # the switch itself runs at the next stabilizer tick
        m.advance(0.002)
        assert m.read(lambda v: v.controller_kind) == value


def test_g1_p_zero_in_flight_upsets_without_skipping_physics(mock_factory, cflib_connect):
    m, cf = _hover(mock_factory, cflib_connect)
    k0 = m.read(lambda v: v.k)
    _set(m, cf, "ctrlINDI.g1_p", 0.0)
    for _ in range(10):  # 0.5 s
        cf.commander.send_position_setpoint(0.0, 0.0, 0.5, 0.0)
        m.advance(0.05)
    assert m.errors == []  # no ZeroDivisionError on the loop
    k1, roll_cmd, uin = m.read(lambda v: (v.k, v.controller.output("cmd_roll"),
                                          float(v.controller.st[L.FS_UIN])))
    steps = k1 - k0
    assert steps >= 500  # every 1 ms physics step ran (plus the ones the param write waited)
    assert abs(uin) == 32000.0 and abs(roll_cmd) == 32000.0  # clamp(±inf) = ±bound_ctrl_input
    # du = ±inf every 2 ms: bang-bang at full roll authority (what the firmware's arithmetic
    # gives; measured: roll rate swings of ±100 °/s, the roll angle stays within a few degrees)
    cmds, rates = set(), []
    for _ in range(100):
        m.advance(0.001)
        c, p = m.read(lambda v: (v.controller.output("cmd_roll"), v.io._fw()["gyro.x"]))
        cmds.add(c)
        rates.append(p)
    assert {-32000.0, 32000.0} <= cmds
    assert max(rates) - min(rates) > 50.0  # °/s; a nominal hover: a few °/s


def test_filt_cutoff_zero_then_switch_does_not_break_the_loop(mock_factory, cflib_connect):
    m, cf = _hover(mock_factory, cflib_connect, seed=6)
    _set(m, cf, "ctrlINDI.filt_cutoff", 0.0)
    _set(m, cf, "stabilizer.controller", 1)
    _set(m, cf, "stabilizer.controller", 3)  # controllerINDIInit with a 0 Hz cutoff
    k0 = m.read(lambda v: v.k)
    m.advance(0.2)
    assert m.errors == []
    assert m.read(lambda v: v.k) - k0 == 200


def test_two_controller_writes_before_a_tick_the_last_wins(mock_factory, cflib_connect):
    """1 then 3 written before the stabilizer's next iteration: the firmware compares the param
    with the active controller there, so INDI stays (was: the queued switch to PID ran and
    reset the param to 1, and the write of 3 was lost; seen as a hang in loaded CI runs)."""
    m = mock_factory(speed="stepped", seed=8, controller=3)
    cf = cflib_connect(m)
    for v in (1, 3):  # no sim step between them: cflib sends the second after the first's reply
        set_and_wait(cf, m, "stabilizer.controller", v)
    m.advance(0.002)
    assert m.read(lambda v: (int(v.params.get("stabilizer.controller")), v.controller_kind)) \
        == (3, 3)


def test_controller_switch_keeps_indi_static_state_and_tick(mock_factory, cflib_connect):
    m, cf = _hover(mock_factory, cflib_connect, seed=7)

    def snap(v):
        st = v.controller.st
        return {"k": v.k, "step": st[L.FS_STEP], "T_inner": st[L.FS_TINNER],
                "thr": st[L.FS_ACTTHRUST], "attdes": st[L.FS_ATTDES:L.FS_ATTDES + 3].tolist(),
                "z": v.io._fw()["sim.z"], "kind": v.controller_kind}

    before = m.read(snap)
    assert before["step"] == before["k"]  # the kernel counts the stabilizer's tick
    assert before["T_inner"] > 20000.0  # hover thrust in motor units
    # 3 -> 1 -> 3 between two stabilizer iterations (what the loop does with the param writes)
    def switch(v):
        v._select_controller(1)
        v._select_controller(3)
        st = v.controller.st
        return (st[L.FS_NU:L.FS_NU + 3].tolist() + st[L.FS_UACT:L.FS_UACT + 3].tolist()
                + st[L.FS_UIN:L.FS_UIN + 3].tolist())

    assert m.read(switch) == [0.0] * 9  # controllerINDIInit zeroes ν, u_act, u_in ...
    mid = m.read(snap)
    assert mid["T_inner"] == before["T_inner"] and mid["thr"] == before["thr"]  # ... only
    assert mid["attdes"] == before["attdes"]
    m.advance(0.001)
    after = m.read(snap)
    assert after["kind"] == 3
    assert after["step"] == after["k"] == before["k"] + 1  # the tick went on counting
    assert after["thr"] > 20000.0  # the first tick after the switch commands hover, not 0
    for _ in range(20):
        cf.commander.send_position_setpoint(0.0, 0.0, 0.5, 0.0)
        m.advance(0.05)
    assert m.read(snap)["z"] == pytest.approx(0.5, abs=0.05)  # no drop after the switch
    assert m.errors == []


def test_a_raising_controller_never_skips_the_physics_step(mock_factory):
    """Defence in depth: a controller exception is recorded, the plant still steps (on the
    last motor command), so time and gravity go on."""
    m = mock_factory(speed="stepped", seed=8, controller=3)

    class Broken:
        vbat_f = 4.2

        def step(self, sp, sensed, tick):
            raise RuntimeError("controller bug")

    m.server.call(lambda: setattr(m.vehicle, "controller", Broken()))
    m.server.call(lambda: m.vehicle.x.__setitem__((0, 2), -1.0))  # 1 m up (NED z = -1), at rest
    m.advance(0.1)
    z = m.read(lambda v: float(v.x[0, 2]))
    assert z == pytest.approx(-1.0 + 0.5 * 9.81 * 0.1 ** 2, abs=0.01)  # free fall, motors off
    assert len(m.errors) > 0 and "controller bug" in m.errors[0]
    m.server.errors.clear()
