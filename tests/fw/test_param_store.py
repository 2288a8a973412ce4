"""The one firmware parameter store: TOC order, C types, defaults with sources, the two policies."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cfindi.errors import ConfigError, ParamError
from cfindi.fw import names as N
from cfindi.fw import toc as fwtoc
from cfindi.fw.params import FwParams, ParamStore, Policy, checked_value, same_value


def _store(policy: Policy) -> ParamStore:
    s = ParamStore(policy=policy)
    s.add("grp.f", "float", 0.1, source="doc A")
    s.add("grp.u8", "uint8_t", 7, source="doc B")
    s.add("grp.ro", "uint8_t", 1, readonly=True, persistent=True, core=True)
    return s


def test_toc_order_types_defaults_and_sources() -> None:
    s = _store(Policy.FIRMWARE)
    assert s.names() == ["grp.f", "grp.u8", "grp.ro"]
    assert [e.ident for e in s.entries] == [0, 1, 2]
    f = s.entry("grp.f")
    assert f.default == float(np.float32(0.1)) != 0.1 and f.source == "doc A"
    ro = s.entry("grp.ro")
    assert ro.type_byte == (fwtoc.PARAM_TYPE_CODES["uint8_t"] | fwtoc.PARAM_EXTENDED
                            | fwtoc.PARAM_CORE | fwtoc.PARAM_RO)
    assert f.pack() == np.float32(0.1).tobytes() and len(s.entry("grp.u8").pack()) == 1
    with pytest.raises(ConfigError):
        s.add("grp.f", "float", 0.0)
    with pytest.raises(ConfigError):
        s.add("nogroup", "float", 0.0)
    with pytest.raises(ConfigError):
        s.add("grp.x", "float128", 0.0)


def test_catalogue_defaults_carry_their_source() -> None:
    s = FwParams()
    assert s.entry("ctrlINDI.g1_p").source == N.SRC_INNER
    mock_like = ParamStore(fwtoc.PARAMS, policy=Policy.FIRMWARE)
    assert mock_like.entry("pm.lowVoltage").source == fwtoc.SRC_GENERAL
    assert mock_like.get("pm.lowVoltage") == float(np.float32(3.2))


def test_firmware_policy_stores_what_the_firmware_stores() -> None:
    s = _store(Policy.FIRMWARE)
    assert math.isnan(s.set("grp.f", float("nan")))  # bytes copied: NaN reaches the consumers
    assert s.set("grp.f", float("inf")) == math.inf
    assert s.set("grp.u8", 257) == 1  # wrapped to uint8_t as C does
    assert s.set("grp.ro", 0) == 0  # the firmware's own code may write a read-only param
    with pytest.raises(ParamError):
        s.set("grp.u8", float("nan"))
    for bad in (None, "1", [1]):  # bad local input: a clear error, not a TypeError
        with pytest.raises(ParamError, match="not a number"):
            s.set("grp.f", bad)
    with pytest.raises(ParamError):
        s.set("grp.none", 1)


def test_validated_policy_refuses_and_leaves_the_store_unchanged() -> None:
    s = _store(Policy.VALIDATED)
    before = (s.as_dict(), s.version)
    for name, bad in (("grp.f", float("nan")), ("grp.f", float("inf")), ("grp.f", 1e39),
                      ("grp.f", "0.2"), ("grp.f", None), ("grp.u8", 256), ("grp.u8", -1),
                      ("grp.u8", 2.5), ("grp.ro", 0), ("grp.none", 1)):
        with pytest.raises(ParamError):
            s.set(name, bad)
    assert (s.as_dict(), s.version) == before
    with pytest.raises(ParamError):  # all or nothing
        s.update({"grp.f": 0.5, "grp.u8": 300})
    assert (s.as_dict(), s.version) == before
    assert s.set("grp.u8", True) == 1 and s.set("grp.f", 0.25) == 0.25


def test_callbacks_run_on_set_only_and_direct_writes_reach_the_vector() -> None:
    s = _store(Policy.FIRMWARE)
    seen: list[float] = []
    s.on_change("grp.f", lambda e: seen.append(e.value))
    vec = s.vector(("grp.f", "grp.u8"))
    assert not vec.flags.writeable and s.vector(("grp.f", "grp.u8")) is vec  # cached
    s.set("grp.f", 0.5)
    assert seen == [0.5] and s.vector(("grp.f", "grp.u8"))[0] == 0.5
    s.entry("grp.u8").value = 3  # the firmware's direct write: no callback, no notification
    assert seen == [0.5] and s.vector(("grp.f", "grp.u8"))[1] == 3.0
    s.reset_defaults()
    assert s.get("grp.u8") == 7 and s.vector(("grp.u8",))[0] == 7.0


def test_checked_value_and_read_back_equality() -> None:
    assert checked_value("a.b", "int16_t", -32768) == -32768
    with pytest.raises(ParamError, match="outside"):
        checked_value("a.b", "int16_t", 32768)
    assert checked_value("a.b", "FP16", 1.0) == 1.0
    with pytest.raises(ParamError, match="overflows"):
        checked_value("a.b", "FP16", 70000.0)
    assert same_value("float", 0.0066146, float(np.float32(0.0066146)))
    assert not same_value("float", 0.0066, 0.0067) and not same_value("float", math.nan, 1.0)
    assert same_value("uint8_t", 3, 3.0)
