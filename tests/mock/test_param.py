"""Params through cflib: read, write, read-only, set-by-name, defaults, persistent store."""
from __future__ import annotations

import threading

import numpy as np
import pytest

from cfindi.mock import MockCrazyflie
from tests.mock.conftest import DEADLINE_S, close, connect, on_board, set_and_wait, wait_until


def _cb_result():
    ev = threading.Event()
    out: list = []

    def cb(*args):
        out.append(args)
        ev.set()

    return ev, out, cb


def test_write_read_back_and_effect(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped")
    cf = cflib_connect(m)
    ev, out, cb = _cb_result()
    cf.param.add_update_callback(group="ctrlINDI", name="g1_p", cb=cb)
    cf.param.set_value("ctrlINDI.g1_p", 0.0072)
    assert ev.wait(DEADLINE_S)
    assert float(out[0][1]) == pytest.approx(0.0072, rel=1e-6)  # the write echo
    assert on_board(m, "ctrlINDI.g1_p") == pytest.approx(0.0072)
    # a sim.* disturbance parameter acts on the plant
    cf.param.set_value("sim.addMass", 0.005)
    assert wait_until(lambda: m.read(lambda v: v.io.added_mass) == pytest.approx(0.005))
    cf.param.set_value("sim.windX", 1.5)
    assert wait_until(lambda: m.read(lambda v: float(v.io.wind_ned[0])) == 1.5)


def test_read_only_and_type_errors(mock_factory, cflib_connect):
    m = mock_factory()
    cf = cflib_connect(m)
    with pytest.raises(AttributeError):
        cf.param.set_value("deck.bcFlow2", 0)  # cflib refuses RO params
    # set-by-name: cflib sends it without waiting; the value must change on board
    cf.param.set_value_raw("flightmode.althold", 0x08, 1)
    assert wait_until(lambda: on_board(m, "flightmode.althold") == 1)


def test_default_value(mock_factory, cflib_connect):
    m = mock_factory()
    cf = cflib_connect(m)
    ev, out, cb = _cb_result()
    cf.param.set_value("posCtrlIndi.K_xi_x", 2.0)
    cf.param.get_default_value("posCtrlIndi.K_xi_x", cb)
    assert ev.wait(DEADLINE_S)
    assert out[0][1] == pytest.approx(1.0)


def test_persistent_store_survives_restart(tmp_path):
    store = tmp_path / "eeprom.json"
    m = MockCrazyflie(port=0, persist=str(store))
    try:
        cf = connect(m.uri)
        el = cf.param.toc.get_element_by_complete_name
        assert el("ring.effect").is_persistent()  # extended type fetched on connect
        assert not el("ctrlINDI.g1_p").is_persistent()
        cf.param.set_value("ring.effect", 3)
        ev, out, cb = _cb_result()
        cf.param.persistent_store("ring.effect", cb)
        assert ev.wait(DEADLINE_S) and out[0] == ("ring.effect", True)
        ev, out, cb = _cb_result()
        cf.param.persistent_get_state("ring.effect", cb)
        assert ev.wait(DEADLINE_S)
        state = out[0][1]
        assert state.is_stored and state.default_value == 6 and state.stored_value == 3
        close(cf, m)
    finally:
        m.stop()
    m = MockCrazyflie(port=0, persist=str(store))  # "reboot": stored value applied at boot
    try:
        cf = connect(m.uri)
        assert cf.param.get_value("ring.effect") == "3"
        ev, out, cb = _cb_result()
        cf.param.persistent_clear("ring.effect", cb)
        assert ev.wait(DEADLINE_S) and out[0] == ("ring.effect", True)
        ev, out, cb = _cb_result()
        cf.param.persistent_get_state("ring.effect", cb)
        assert ev.wait(DEADLINE_S) and not out[0][1].is_stored
        close(cf, m)
    finally:
        m.stop()
    m = MockCrazyflie(port=0, persist=str(store))
    try:
        assert on_board(m, "ring.effect") == 6
    finally:
        m.stop()


def test_controller_switch_and_filt_cutoff_on_reinit(mock_factory, cflib_connect):
    """Gains act at once; ctrlINDI.filt_cutoff only when the controller is (re)initialised."""
    from cfindi.fw import indi_layout as L
    from cfindi.fw.indi import PARAM_ORDER

    m = mock_factory(speed="stepped", controller=3)
    cf = cflib_connect(m)
    def coef():
        return m.read(lambda v: v.controller.st[L.FS_COEF_PQ:L.FS_COEF_PQ + 5].copy())

    c8 = coef()
    set_and_wait(cf, m, "ctrlINDI.filt_cutoff", 20.0)
    set_and_wait(cf, m, "ctrlINDI.g1_p", 0.007)
    g1_p = PARAM_ORDER.index("ctrlINDI.g1_p")  # the vector the INDI kernel reads
    assert m.read(lambda v: v.controller.ctrl.params.vector(PARAM_ORDER)[g1_p]) \
        == pytest.approx(0.007)
    m.advance(0.05)
    assert np.array_equal(coef(), c8)  # cutoff not applied in flight: no re-init
    # toggle 3 -> 1 -> 3 as the recipe says; each switch runs at the next stabilizer tick
    for kind in (1, 3):
        set_and_wait(cf, m, "stabilizer.controller", kind)
        m.advance(0.002)
        assert m.read(lambda v: v.controller_kind) == kind
    c20 = coef()
    assert not np.array_equal(c20, c8)
    # the new coefficients are the 20 Hz Butterworth at 500 Hz: unit DC gain (b sum / a sum)
    b0, b1, b2, a1, a2 = c20
    assert (b0 + b1 + b2) / (1 + a1 + a2) == pytest.approx(1.0)
    assert b0 > c8[0]  # a higher cutoff has larger b coefficients


def test_indi_names_types_defaults_and_live_logs(mock_factory, cflib_connect):
    from cflib.crazyflie.log import LogConfig

    from cfindi.fw import names
    from tests.mock.test_setpoints import _stream

    m = mock_factory(speed="stepped", seed=5, controller=3)
    cf = cflib_connect(m)
    for p in names.INDI_PARAMS + names.PID_PARAMS:
        el = cf.param.toc.get_element_by_complete_name(p.name)
        assert el is not None and el.ctype == p.ctype, p.name
        assert float(cf.param.get_value(p.name)) == pytest.approx(p.default, rel=1e-6), p.name
    for lv in names.INDI_LOGS:
        el = cf.log.toc.get_element_by_complete_name(lv.name)
        assert el is not None and el.ctype == lv.ctype, lv.name
    _stream(m, lambda: cf.commander.send_position_setpoint(0, 0, 0.5, 0), 3.0)
    conf = LogConfig("indi", 10)
    for n in ("ctrlINDI.cmd_thrust", "posCtrlIndi.T_incremented", "posCtrlIndi.posRef_z",
              "ctrlINDI.rate_d[0]"):
        conf.add_variable(n, "float")
    got: list[dict] = []
    ev = threading.Event()
    conf.data_received_cb.add_callback(lambda ts, d, c: (got.append(dict(d)), ev.set()))
    cf.log.add_config(conf)
    conf.start()
    assert wait_until(lambda: conf.started)
    _stream(m, lambda: cf.commander.send_position_setpoint(0, 0, 0.5, 0), 0.1)
    assert ev.wait(DEADLINE_S)
    d = got[-1]
    # hover thrust of the firmware INDI: 9.81 / K_thr = 39 668 motor units (firmware-indi.md 2.1)
    assert 35000 < d["ctrlINDI.cmd_thrust"] < 44000
    assert d["posCtrlIndi.T_incremented"] == pytest.approx(d["ctrlINDI.cmd_thrust"], rel=0.05)
    assert d["posCtrlIndi.posRef_z"] == pytest.approx(-0.5)  # NED signs in the outer loop


def test_on_board_change_is_pushed_to_cflib(mock_factory, cflib_connect):
    m = mock_factory()
    cf = cflib_connect(m)
    got = threading.Event()
    cf.param.add_update_callback(group="sim", name="windY", cb=lambda n, v: got.set())
    m.set_param("sim.windY", -2.5)  # VALUE_UPDATED [01, id, value]
    assert got.wait(DEADLINE_S)
    assert float(cf.param.get_value("sim.windY")) == -2.5
