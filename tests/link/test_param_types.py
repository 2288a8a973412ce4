"""Parameter values are checked against the TOC type before anything is sent."""
from __future__ import annotations

import math

import pytest

from cfindi.errors import ParamError
from cfindi.link.params import ParamInfo, coerce, same_value

F = ParamInfo("ctrlINDI.g1_p", "float", False, False)
U8 = ParamInfo("stabilizer.controller", "uint8_t", False, False)


def test_float_rounds_to_float32():
    v = coerce(F, 0.0066146)
    assert v != 0.0066146 and math.isclose(v, 0.0066146, rel_tol=1e-7)
    assert same_value(F, v, 0.0066146)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "3", None, 1e39])
def test_non_finite_or_non_numbers_are_refused(bad):
    with pytest.raises(ParamError):
        coerce(F, bad)


@pytest.mark.parametrize("bad", [256, -1, 2.5])
def test_integer_range_and_integrality(bad):
    with pytest.raises(ParamError):
        coerce(U8, bad)


def test_integers_and_bools_accepted():
    assert coerce(U8, 3) == 3 and coerce(U8, 3.0) == 3 and coerce(U8, True) == 1
