"""INDI parameter sets: validation (offline) and upload/read-back/diff against the mock over UDP."""
from __future__ import annotations

import pytest

from cfindi.errors import ConfigError
from cfindi.fw import link_names as N
from cfindi.params.indi_set import load_param_set, param_set_from_dict, upload_order, validate
from cfindi.params.upload import diff, show, upload

GOOD = {"ctrlINDI.g1_p": 0.0070, "ctrlINDI.g1_q": 0.0055, "ctrlINDI.filt_cutoff": 10.0,
        "posCtrlIndi.K_xi_x": 1.2, N.CONTROLLER: 3}


def test_layouts_flatten_to_firmware_names(tmp_path):
    p = tmp_path / "set.toml"
    p.write_text('[ctrlINDI]\ng1_p = 0.007\nfilt_cutoff = { value = 9.0, source = "test" }\n'
                 '[posCtrlIndi]\nK_xi_x = 1.0\n')
    s = load_param_set(p)
    assert s.values == {"ctrlINDI.g1_p": 0.007, "ctrlINDI.filt_cutoff": 9.0, "posCtrlIndi.K_xi_x": 1.0}


def test_identification_output_is_valid_input(tmp_path):
    from cfindi.ident.paramfile import write_params

    path = write_params(tmp_path / "ident.toml", {"ctrlINDI.g1_p": 0.0068, "ctrlINDI.g1_q": 0.0051},
                        ci95={"ctrlINDI.g1_p": 1e-4}, not_uploadable={"K_thr": 2.5e-4},
                        source="flight.csv", estimator="effectiveness")
    s = load_param_set(path)
    assert s.values == {"ctrlINDI.g1_p": 0.0068, "ctrlINDI.g1_q": 0.0051}
    assert validate(s) == pytest.approx(s.values)


@pytest.mark.parametrize("bad, msg", [
    ({"ctrlINDI.g1_p": -0.006}, "unsafe"),
    ({"ctrlINDI.filt_cutoff": 400.0}, "unsafe"),
    ({"ctrlINDI.outerLoopActive": 0}, "unsafe"),
    ({N.CONTROLLER: 1}, "unsafe"),
    ({"ctrlINDI.nope": 1.0}, "unknown"),
    ({"stabilizer.estimator": 2}, "not part of an INDI"),
    ({"ctrlINDI.outerLoopActive": 1.5}, "not an integer"),
])
def test_unsafe_or_unknown_values_are_refused_offline(bad, msg):
    with pytest.raises(ConfigError, match=msg):
        validate(param_set_from_dict(bad))


def test_nan_is_refused_when_reading():
    with pytest.raises(ConfigError, match="finite"):
        param_set_from_dict({"ctrlINDI.g1_p": float("nan")})


def test_controller_goes_last():
    order = upload_order({N.CONTROLLER: 3, "ctrlINDI.g1_p": 0.007, "posCtrlIndi.K_xi_x": 1.0})
    assert [n for n, _ in order] == ["ctrlINDI.g1_p", "posCtrlIndi.K_xi_x", N.CONTROLLER]


@pytest.fixture
def vehicle(tmp_path):
    from cfindi.link import Vehicle
    from cfindi.mock import MockCrazyflie

    m = MockCrazyflie(port=0, speed="realtime", seed=2)
    v = Vehicle(m.uri, cache_dir=tmp_path / "toc")
    v.connect(10.0)
    yield v, m
    v.close()
    m.stop()


def test_upload_round_trip_in_order_and_diff(vehicle):
    v, m = vehicle
    order: list[str] = []
    for name in GOOD:
        m.server.call(lambda n=name: m.core.params.on_change(n, lambda e, n=n: order.append(n)))
    s = param_set_from_dict(GOOD, "test")
    before = diff(v, s)
    assert any(differs for *_, differs in before)
    rep = upload(v, s)
    assert order[-1] == N.CONTROLLER and set(order) == set(GOOD)
    assert [w[0] for w in rep.written][-1] == N.CONTROLLER
    for name, _old, new, back in rep.written:
        assert back == pytest.approx(new, rel=1e-6)
    assert not any(differs for *_, differs in diff(v, s))
    shown = show(v)
    assert shown["ctrlINDI.g1_p"] == pytest.approx(0.0070, rel=1e-6) and shown[N.CONTROLLER] == 3
    assert m.read(lambda veh: veh.controller_kind) == 3


def test_second_upload_with_new_cutoff_toggles_the_controller(vehicle):
    v, _m = vehicle
    upload(v, param_set_from_dict(GOOD, "a"))
    rep = upload(v, param_set_from_dict({**GOOD, "ctrlINDI.filt_cutoff": 12.0}, "b"))
    assert rep.reinitialised
    assert v.params.get("ctrlINDI.filt_cutoff") == 12.0


def test_bad_set_is_refused_before_anything_is_sent(vehicle):
    v, m = vehicle
    before = v.params.get("ctrlINDI.g1_p")
    tx = v.stats().tx_packets
    with pytest.raises(ConfigError, match="nothing sent"):
        upload(v, param_set_from_dict({"ctrlINDI.g1_p": 0.008, "ctrlINDI.g1_q": -1.0}, "bad"))
    assert v.params.get("ctrlINDI.g1_p") == before
    assert v.stats().tx_packets - tx <= 3  # only the read above (and pings), no write


def test_persist_reports_volatile_indi_params(vehicle):
    v, _m = vehicle
    rep = upload(v, param_set_from_dict({"ctrlINDI.g1_p": 0.0066}, "p"), persist=True)
    assert "ctrlINDI.g1_p" in rep.not_persistent


def test_cli_upload_show_diff(vehicle, tmp_path, capsys):
    from cfindi.cli.main import main

    _v, m = vehicle
    f = tmp_path / "set.toml"
    f.write_text('[params]\n"ctrlINDI.g1_p" = 0.0071\n"posCtrlIndi.K_xi_x" = 1.1\n')
    assert main(["params", "diff", str(f), "--uri", m.uri]) == 1
    assert main(["params", "upload", str(f), "--uri", m.uri]) == 0
    assert main(["params", "diff", str(f), "--uri", m.uri]) == 0
    assert main(["params", "show", "--uri", m.uri, "--group", "posCtrlIndi", "--json"]) == 0
    assert '"posCtrlIndi.K_xi_x": 1.1' in capsys.readouterr().out
    bad = tmp_path / "bad.toml"
    bad.write_text('"ctrlINDI.filt_cutoff" = 1000.0\n')
    assert main(["params", "upload", str(bad), "--uri", m.uri]) == 2
    assert "unsafe" in capsys.readouterr().err


def test_identified_physical_g2_of_cf21_is_accepted_but_absurd_g2_refused(tmp_path):
    """The cf21 plant's identified g2 (~0.015, docs/identification.md) must pass validation."""
    from cfindi.ident.paramfile import write_params

    path = write_params(tmp_path / "ident.toml", {"ctrlINDI.g1_r": 0.0017, "ctrlINDI.g2": 0.0155},
                        source="flight.csv", estimator="effectiveness")
    assert validate(load_param_set(path))["ctrlINDI.g2"] == pytest.approx(0.0155)
    with pytest.raises(ConfigError, match="unsafe"):
        validate(param_set_from_dict({"ctrlINDI.g2": 0.5}))


def test_unknown_flying_state_refuses_the_controller_switch(vehicle):
    """Regression (issue 13 item 2): a supervisor read that gets no answer used to count as
    "not flying" (cflib answers 0 on a timeout; the guard swallowed every exception), so an
    upload on a lossy link could switch the controller of a flying vehicle."""
    from cfindi.errors import LinkError, ParamError

    v, m = vehicle
    assert v.supervisor_state()["is_flying"] is False  # answered: known, on the ground
    ctrl_before = m.read(lambda veh: veh.controller_kind)
    assert ctrl_before != N.CONTROLLER_INDI  # so the upload must switch (and ask the supervisor)
    m.set_faults(loss_out=1.0)  # every answer of the vehicle is lost (commands still arrive)
    try:
        with pytest.raises(LinkError, match="unknown"):
            v.supervisor_state()
        with pytest.raises(ParamError, match="cannot tell whether the vehicle is flying"):
            upload(v, param_set_from_dict(GOOD, "lossy"))
    finally:
        m.set_faults(loss_out=0.0)
    assert m.read(lambda veh: veh.controller_kind) == ctrl_before  # nothing was switched
    g1p = m.server.call(lambda: m.core.params.get("ctrlINDI.g1_p"))
    assert g1p != pytest.approx(GOOD["ctrlINDI.g1_p"])  # and no value was written
