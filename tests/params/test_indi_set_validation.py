"""INDI parameter sets offline: every problem of a refused set is listed, the inclusive plausibility
bounds, validation against a vehicle's TOC, malformed layouts refused with a message."""
from __future__ import annotations

import dataclasses

import pytest

from cfindi.errors import ConfigError
from cfindi.fw import link_names as N
from cfindi.link.params import ParamInfo
from cfindi.params.indi_set import ParamSet, load_param_set, param_set_from_dict, upload_order, validate


def _toc(*extra: ParamInfo) -> dict[str, ParamInfo]:
    base = [ParamInfo("ctrlINDI.g1_p", "float", False, False),
            ParamInfo("ctrlINDI.g1_q", "float", False, False),
            ParamInfo("ctrlINDI.outerLoopActive", "uint8_t", False, False),
            ParamInfo(N.CONTROLLER, "uint8_t", False, False)]
    return {p.name: p for p in (*base, *extra)}


def _problems(exc: pytest.ExceptionInfo) -> list[str]:
    return str(exc.value).splitlines()[1:]


def test_every_problem_of_a_refused_set_is_listed_offline() -> None:
    bad = {"ctrlINDI.g1_p": -0.006,          # inverts the control
           "ctrlINDI.outerLoopActive": 0.5,  # not an integer for a uint8_t
           "ctrlINDI.nope": 1.0,             # not in the firmware catalogue
           "posCtlPid.xKp": 2.0,             # a PID gain is not part of an INDI set
           "ctrlINDI.g1_q": 0.0055}          # fine, but nothing is sent
    with pytest.raises(ConfigError, match="nothing sent") as exc:
        validate(param_set_from_dict(bad, "bad.toml"))
    lines = _problems(exc)
    assert len(lines) == 4
    assert lines[0].strip() == "ctrlINDI.g1_p = -0.006: unsafe, allowed [0.0001, 0.05]"
    assert "not an integer" in lines[1]
    assert "ctrlINDI.nope: unknown firmware parameter" in lines[2]
    assert "posCtlPid.xKp: not part of an INDI parameter set" in lines[3]


def test_every_problem_is_listed_against_a_toc() -> None:
    toc = _toc(ParamInfo("ctrlINDI.g2", "float", True, False))  # read-only on this vehicle
    bad = {"posCtlPid.xKp": 2.0,             # not INDI, whatever the TOC says
           "ctrlINDI.g2": 0.01,              # read-only here
           "ctrlINDI.filt_cutoff": 10.0,     # in the catalogue, but not in this vehicle's TOC
           "ctrlINDI.outerLoopActive": 300,  # overflows uint8_t
           "ctrlINDI.g1_p": 0.5,             # unsafe
           "ctrlINDI.g1_q": 0.0055}
    with pytest.raises(ConfigError) as exc:
        validate(param_set_from_dict(bad), toc)
    lines = _problems(exc)
    assert len(lines) == 5
    assert "posCtlPid.xKp: not part of an INDI parameter set" in lines[0]
    assert "ctrlINDI.g2: read-only" in lines[1]
    assert "ctrlINDI.filt_cutoff: not in the vehicle's parameter TOC" in lines[2]
    assert "outside [0, 255]" in lines[3]
    assert "ctrlINDI.g1_p = 0.5: unsafe" in lines[4]


def test_toc_types_decide_the_stored_values() -> None:
    toc = _toc()
    out = validate(param_set_from_dict({"ctrlINDI.g1_p": 0.0066, "ctrlINDI.outerLoopActive": 1.0,
                                        N.CONTROLLER: 3}), toc)
    assert out == {"ctrlINDI.g1_p": pytest.approx(0.0066, rel=1e-7), "ctrlINDI.outerLoopActive": 1,
                   N.CONTROLLER: 3}
    assert isinstance(out["ctrlINDI.outerLoopActive"], int)
    assert out["ctrlINDI.g1_p"] != 0.0066  # stored as the firmware's float32


def test_indi_parameter_of_a_newer_firmware_has_only_its_type_checked() -> None:
    """A name of the INDI groups that this vehicle's TOC lists but the catalogue does not know has
    no plausibility range: it is accepted with any finite value of its type (negative too)."""
    toc = _toc(ParamInfo("ctrlINDI.future_gain", "float", False, False))
    assert validate(param_set_from_dict({"ctrlINDI.future_gain": -3.5}), toc) == {"ctrlINDI.future_gain": -3.5}
    assert validate(param_set_from_dict({"ctrlINDI.future_gain": 1e6}), toc) == {"ctrlINDI.future_gain": 1e6}


@pytest.mark.parametrize("name, value", [
    ("ctrlINDI.g2", 0.0), ("ctrlINDI.g2", 0.05),            # [0, 0.05]
    ("ctrlINDI.g1_p", 1e-4), ("ctrlINDI.g1_p", 0.05),
    ("ctrlINDI.outerLoopActive", 1), (N.CONTROLLER, 3),     # single-value ranges
    ("posCtrlIndi.pq_clamping", 30.0),
])
def test_plausibility_bounds_are_inclusive(name: str, value: float) -> None:
    assert validate(param_set_from_dict({name: value})) == {name: pytest.approx(value, rel=1e-7)}


def test_controller_and_flat_names_read_from_a_file(tmp_path) -> None:
    p = tmp_path / "set.toml"
    p.write_text('"stabilizer.controller" = 3\n"ctrlINDI.g1_p" = 0.007\n')
    s = load_param_set(p)
    assert validate(s) == {N.CONTROLLER: 3, "ctrlINDI.g1_p": pytest.approx(0.007, rel=1e-7)}
    # the controller switch is sent once, last, even when the file lists it first
    assert [n for n, _ in upload_order(s.values)] == ["ctrlINDI.g1_p", N.CONTROLLER]


def test_meta_tables_are_skipped_wherever_they_appear(tmp_path) -> None:
    p = tmp_path / "flat.toml"
    p.write_text('[meta]\nsource = "hand-tuned"\n[ci95]\n"ctrlINDI.g1_p" = 1e-4\n'
                 '[ctrlINDI]\ng1_p = 0.007\n[not_uploadable]\nK_thr = 2.5e-4\n[posCtrlIndi]\nK_xi_x = 1.0\n')
    assert load_param_set(p).values == {"ctrlINDI.g1_p": 0.007, "posCtrlIndi.K_xi_x": 1.0}


@pytest.mark.parametrize("data, msg", [
    ({"g1_p": 0.007}, "not a firmware parameter name"),
    ({"ctrlINDI": {"value": 0.007}}, "not a firmware parameter name"),
    ({"ctrlINDI.g1_p": {"source": "x"}}, "without 'value'"),
    ({"ctrlINDI.g1_p": "0.007"}, "is not a number"),
    ({"meta": {"source": "x"}}, "no parameters"),
])
def test_malformed_layouts_are_refused_with_a_message(data: dict, msg: str) -> None:
    with pytest.raises(ConfigError, match=msg):
        param_set_from_dict(data, "in.toml")


def test_booleans_read_as_integers() -> None:
    assert param_set_from_dict({"ctrlINDI.outerLoopActive": True}).values == {"ctrlINDI.outerLoopActive": 1}


def test_param_set_is_immutable() -> None:
    s = param_set_from_dict({"ctrlINDI.g1_p": 0.007}, "a")
    assert len(s) == 1 and s.source == "a"
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.source = "b"  # type: ignore[misc]
    assert isinstance(s, ParamSet)


def test_regression_upper_bound_refused_after_float32_rounding() -> None:
    """Regression: the bound check compared the float32-stored value with the float64 bound, so
    ``ctrlINDI.g1_p = 0.05`` (float32 0.0500000007) was refused as "unsafe, allowed [0.0001,
    0.05]"; just above the bound at float32 precision is still refused."""
    assert validate(param_set_from_dict({"ctrlINDI.g1_p": 0.05}))["ctrlINDI.g1_p"] == pytest.approx(0.05)
    with pytest.raises(ConfigError, match="unsafe"):
        validate(param_set_from_dict({"ctrlINDI.g1_p": 0.0500001}))


def test_integer_typed_toc_entry_with_fractional_range_refuses_cleanly() -> None:
    """A vehicle whose TOC types an INDI float as an integer: the range check still gives a
    message (no crash on rounding the bound 1e-4 to the integer type)."""
    toc = {"ctrlINDI.g1_p": ParamInfo("ctrlINDI.g1_p", "uint8_t", False, False)}
    with pytest.raises(ConfigError, match="unsafe"):
        validate(param_set_from_dict({"ctrlINDI.g1_p": 0}), toc)
