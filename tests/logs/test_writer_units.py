"""default_units: the firmware units of known log names, general TOC and INDI groups alike."""
from __future__ import annotations

from cfindi.fw import names
from cfindi.logs.writer import default_units


def test_indi_log_variables_get_their_units() -> None:
    # the INDI log table was read under a name fw/names.py does not define, and the failure was
    # swallowed: every ctrlINDI.*/posCtrlIndi.* column was written without a unit
    indi = names.INDI_LOGS[0]
    got = default_units([indi.name, "stateEstimate.x", "no.such"])
    assert got == {indi.name: indi.unit, "stateEstimate.x": "m"}
    assert indi.unit  # a real unit, e.g. "motor units"
