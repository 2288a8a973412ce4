"""Bad input everywhere: one clear error, nothing sent to the vehicle.

Every case of tests/reliability/bad_cases.py (the table in docs/reliability.md) runs against a
mock whose received packets are recorded (its packet dispatcher is wrapped; the packets still
come through real cflib over real UDP). "Nothing sent" is proven on the mock side: no packet at
all for refusals before connecting, and for refusals on a connected link no packet other than
link control (port 15: cflib's latency pings) and every parameter value unchanged.
"""
from __future__ import annotations

import threading

import pytest

from cfindi.cli.main import main
from cfindi.errors import ConfigError, ParamError
from cfindi.mock import MockCrazyflie
from tests.reliability import bad_cases as C

KNOWN_DEFECTS: dict[str, str] = {}  # case -> open defect id in docs/reliability.md


class Recorder:
    def __init__(self, m: MockCrazyflie) -> None:
        self.m = m
        self.packets: list[tuple[int, int, bytes]] = []
        self.lock = threading.Lock()
        orig = m.core.dispatch

        def dispatch(pkt, out):
            with self.lock:
                self.packets.append((pkt.port, pkt.channel, pkt.data))
            return orig(pkt, out)

        m.core.dispatch = dispatch

    def clear(self) -> None:
        """Forget what arrived so far, after the mock has served every datagram already sent
        (two calls on its loop: each poll runs the queued calls, then reads the socket), so a
        previous test's last packets are not recorded as this test's."""
        for _ in range(2):
            self.m.server.call(lambda: None)
        with self.lock:
            self.packets.clear()

    def vehicle_packets(self) -> list[tuple[int, int, bytes]]:
        with self.lock:
            return [p for p in self.packets if p[0] != 15]

    def params(self) -> dict[str, float]:
        return self.m.server.call(lambda: {e.full_name: e.value for e in self.m.core.param_toc.entries})


def _recorded_mock():
    m = MockCrazyflie(port=0, speed="realtime", seed=3)
    yield Recorder(m)
    errors = m.errors
    m.stop()
    assert not errors, errors[0]


@pytest.fixture(scope="module")
def rec():
    """The mock of the zero-packet cases: no client stays connected to it."""
    yield from _recorded_mock()


@pytest.fixture(scope="module")
def rec_connected():
    """A second mock, for the cases on a connected link (:func:`vehicle`): its latency pings
    must not reach the zero-packet cases' mock whatever the test order (they did under
    pytest-randomly: 'assert [(15, 0, ...)] == []')."""
    yield from _recorded_mock()


@pytest.fixture(scope="module")
def toc_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("toc")


@pytest.fixture
def vehicle(rec_connected, toc_cache):
    """Connected per test (TOC cached: fast). Module-scoped, it sat idle while other tests ran
    and its wall-clock link monitor declared it lost on a loaded machine (shake run 3, load
    average ~19: 'not connected (state lost)' in four cases)."""
    from cfindi.link import Vehicle

    v = Vehicle(rec_connected.m.uri, cache_dir=toc_cache)
    v.connect(timeout=10.0)
    yield v
    v.close()


def _run_cli(argv: list[str], capsys) -> tuple[int, str]:
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse
        rc = int(exc.code or 0)
    err = capsys.readouterr().err
    return rc, err


def _one_clear_error(err: str, expect: str) -> None:
    assert "Traceback" not in err, err
    lines = [ln for ln in err.splitlines() if "error" in ln.lower()]
    assert len(lines) == 1, err
    assert expect.lower() in err.lower(), err


def _is_command(p: tuple[int, int, bytes]) -> bool:
    """A packet that changes the vehicle: param write / set-by-name / persistent store or clear
    (port 2 ch 2, ch 3 cmds 0, 3, 5), setpoints (3, 7), localization (6), high-level (8),
    supervisor (9), platform arming (13 ch 0), memory write (4 ch 2)."""
    port, ch, data = p
    if port == 2:
        return ch == 2 or (ch == 3 and bool(data) and data[0] in (0, 3, 5))
    return port in (3, 6, 7, 8, 9) or (port == 13 and ch == 0) or (port == 4 and ch == 2)


def _file(tmp_path, name: str, text) -> str:
    p = tmp_path / name
    if text is None:
        return str(p)  # does not exist
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding="utf-8")
    return str(p)


@pytest.mark.parametrize("text,expect", [c[1:] for c in C.MISSIONS], ids=[c[0] for c in C.MISSIONS])
def test_bad_mission_file(text, expect, rec, tmp_path, capsys):
    path = _file(tmp_path, "mission.toml", text)
    rec.clear()
    rc, err = _run_cli(["fly", path, "--uri", rec.m.uri, "--out", str(tmp_path / "out")], capsys)
    assert rc == 2
    _one_clear_error(err, expect)
    assert rec.packets == []  # refused before connecting: the vehicle saw nothing


@pytest.mark.parametrize("text,expect", [c[1:] for c in C.PARAM_FILES],
                         ids=[c[0] for c in C.PARAM_FILES])
def test_bad_parameter_file(text, expect, rec, tmp_path, capsys):
    path = _file(tmp_path, "indi.toml", text)
    before = rec.params()
    rec.clear()
    rc, err = _run_cli(["params", "upload", path, "--uri", rec.m.uri], capsys)
    assert rc == 2
    _one_clear_error(err, expect)
    assert rec.packets == []
    assert rec.params() == before


@pytest.mark.parametrize("data,expect", [c[1:] for c in C.LOGS], ids=[c[0] for c in C.LOGS])
def test_bad_log_file(data, expect, rec, tmp_path, capsys):
    path = _file(tmp_path, "flight.csv", data)
    rec.clear()
    rc, err = _run_cli(["estimate", "effectiveness", path, "--no-plots"], capsys)
    assert rc == 2
    _one_clear_error(err, expect)
    assert rec.packets == []


def _cli_params():
    for name, argv, expect in C.CLI_ARGS:
        marks = ()
        if name in KNOWN_DEFECTS:  # strict: turns red once fixed, so the mark gets removed
            marks = pytest.mark.xfail(strict=True, reason=f"known defect {KNOWN_DEFECTS[name]} "
                                                          "(docs/reliability.md)")
        yield pytest.param(argv, expect, id=name, marks=marks)


@pytest.mark.parametrize("argv,expect", list(_cli_params()))
def test_bad_cli_arguments(argv, expect, rec, capsys):
    rec.clear()
    rc, err = _run_cli([a.replace("{uri}", rec.m.uri) for a in argv], capsys)
    assert rc == 2
    _one_clear_error(err, expect)
    assert rec.packets == []


def test_mission_with_unsafe_parameter_set_is_refused_after_connecting(rec, tmp_path, capsys):
    """The set is valid TOML but unsafe: refused at preflight, after the connection, before any
    parameter write, arming or setpoint."""
    (tmp_path / "indi.toml").write_text('"ctrlINDI.g1_p" = -0.01\n', encoding="utf-8")
    (tmp_path / "m.toml").write_text('[mission]\nname = "unsafe"\nmode = "onboard"\n'
                                     'params = "indi.toml"\n' + C.ARM_TAKEOFF + C.LAND, encoding="utf-8")
    before = rec.params()
    rec.clear()
    rc, err = _run_cli(["fly", str(tmp_path / "m.toml"), "--uri", rec.m.uri,
                        "--out", str(tmp_path / "out")], capsys)
    assert rc == 2 and "unsafe" in err
    sent = rec.vehicle_packets()
    assert sent, "the mission should have connected (TOC) before refusing"
    writes = [p for p in sent if _is_command(p)]
    # the one exception is cflib's own close_link(), which always sends a zero RPYT setpoint
    # (roll = pitch = yaw rate = 0, thrust 0: motors stay off)
    assert writes in ([], [(3, 0, bytes(14))]), writes[:3]
    assert rec.params() == before


def test_offline_validation_refuses_every_bad_value_at_once():
    from cfindi.params.indi_set import param_set_from_dict, validate

    pset = param_set_from_dict({"ctrlINDI.g1_p": -1.0, "ctrlINDI.g1_q": 0.006,
                                "ctrlINDI.nope": 1.0}, "t")
    with pytest.raises(ConfigError) as info:
        validate(pset)
    msg = str(info.value)
    assert "g1_p" in msg and "nope" in msg and "g1_q" not in msg and "nothing sent" in msg


# -- on a connected link (a vehicle per test, on its own mock: any test order) --
@pytest.mark.parametrize("name,value,expect", [c[1:] for c in C.PARAM_VALUES],
                         ids=[c[0] for c in C.PARAM_VALUES])
def test_bad_parameter_value(name, value, expect, rec_connected, vehicle):
    rec = rec_connected
    before = rec.params()
    rec.clear()
    with pytest.raises(ParamError, match=expect) as info:
        vehicle.params.set(name, value)
    assert "\n" not in str(info.value)
    assert rec.vehicle_packets() == []  # no write, no read: refused before cflib
    assert rec.params() == before


def test_error_line_names_the_sub_command(tmp_path, capsys):
    """D4 regression: estimate's --command option used to overwrite the sub-command name."""
    rc, err = _run_cli(["estimate", "effectiveness", str(tmp_path / "none.csv"), "--no-plots"],
                       capsys)
    assert rc == 2 and err.startswith("cfindi estimate: error:"), err
