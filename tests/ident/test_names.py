"""Every firmware name used by identification/analysis exists in the firmware catalogues."""
from __future__ import annotations

from cfindi.fw import ident_names as FN
from cfindi.fw import names, toc


def test_log_names_are_firmware_log_variables():
    known = set(names.LOG_BY_NAME) | {v.name for v in toc.LOG_VARS}
    missing = [n for n in FN.LOG_NAMES if n not in known]
    assert not missing, missing


def test_param_names_are_firmware_parameters():
    missing = [n for n in FN.PARAM_NAMES if n not in names.PARAM_BY_NAME]
    assert not missing, missing
    assert FN.K_THR_KEY not in names.PARAM_BY_NAME          # compile-time, not uploadable


def test_sim_names_are_not_firmware_names():
    for n in (FN.SIM_ACC_REF_Z, FN.SIM_ACC_F_Z):
        assert n.startswith("sim.") and n not in names.LOG_BY_NAME
