"""TOC entries the firmware has (names, types, flags as cflib reads them) and their values."""
from __future__ import annotations

import pytest

from cfindi.fw import toc as fwtoc
from tests.mock.conftest import set_and_wait

LOGS = {  # name -> fw type (stabilizer.c, controller_pid.c, system.c, pm_stm32f4.c, mem.c)
    **{f"controller.{n}": "float" for n in (
        "cmd_thrust cmd_roll cmd_pitch cmd_yaw r_roll r_pitch r_yaw accelz actuatorThrust "
        "roll pitch yaw rollRate pitchRate yawRate").split()},
    "controller.ctr_yaw": "int16_t",
    **{f"ctrltarget.{n}": "float" for n in "x y z vx vy vz ax ay az roll pitch yaw thrust".split()},
    **{f"ctrltarget.mode_{n}": "uint8_t" for n in "x y z roll pitch yaw quat".split()},
    "stabilizer.intToOut": "uint32_t", "sys.testLogParam": "int8_t",
    "supervisor.accNorm": "float", "memTst.errCntW": "uint32_t",
    "pm.extVbat": "float", "pm.extVbatMV": "uint16_t", "pm.extCurr": "float",
    "pm.chargeCurrent": "float",
}
PARAMS = {"supervisor.spinupTimeout": "uint16_t", "supervisor.crashDetectGs": "float",
          "system.testLogParam": "uint8_t", "memTst.resetW": "uint8_t",
          **{f"deck.{n}": "uint8_t" for n, _ in fwtoc.DECK_PARAMS}}


def test_log_and_param_tocs_have_the_firmware_entries(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped")
    cf = cflib_connect(m)
    log_el = cf.log.toc.get_element_by_complete_name
    par_el = cf.param.toc.get_element_by_complete_name
    for name, ctype in LOGS.items():
        el = log_el(name)
        assert el is not None and el.ctype == ctype, name
    for name, ctype in PARAMS.items():
        el = par_el(name)
        assert el is not None and el.ctype == ctype, name
    assert len(fwtoc.DECK_PARAMS) == 26
    for n, _ in fwtoc.DECK_PARAMS:
        assert par_el(f"deck.{n}").get_readable_access() == "RO"
    core = {s.name: s.core for s in fwtoc.PARAMS}
    assert core["pm.lowVoltage"] and core["pm.criticalLowVoltage"]  # PARAM_ADD_CORE in fw
    assert m.read(lambda v: v.params.entry("pm.lowVoltage").type_byte
                  & fwtoc.PARAM_CORE)
    assert cf.param.get_value("deck.bcFlow2") == "1"  # default: a flow deck is fitted
    assert cf.param.get_value("deck.bcFlow") == "0" and cf.param.get_value("deck.bcLoco") == "0"


def test_no_flow_deck_option(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", flow_deck=False)
    cf = cflib_connect(m)
    assert cf.param.get_value("deck.bcFlow2") == "0"


def test_values_follow_the_vehicle(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", controller=1)
    cf = cflib_connect(m)
    set_and_wait(cf, m, "system.testLogParam", 200)
    getter = m.core.log_toc.by_name
    assert m.read(lambda v: getter["sys.testLogParam"].getter()) == 200 - 256  # int8 view
    assert m.read(lambda v: getter["supervisor.accNorm"].getter()) == pytest.approx(1.0, abs=0.05)
    for _ in range(40):  # PID take-off: controller.* are the PID's own variables
        cf.commander.send_position_setpoint(0.0, 0.0, 0.5, 0.0)
        m.advance(0.05)
    thr = m.read(lambda v: getter["controller.actuatorThrust"].getter())
    assert 20000.0 < thr < 60000.0
    assert m.read(lambda v: getter["ctrltarget.mode_z"].getter()) == 1  # modeAbs
    assert m.read(lambda v: getter["ctrltarget.z"].getter()) == pytest.approx(0.5)
    assert m.read(lambda v: getter["controller.accelz"].getter()) == pytest.approx(1.0, abs=0.2)
