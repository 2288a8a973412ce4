"""`cfindi swarm`: refusals are exit code 2 and nothing is flown."""
from __future__ import annotations

from pathlib import Path

import socket
import time

from cfindi.cli.main import main

PAIR = str(Path(__file__).resolve().parents[2] / "missions" / "swarm" / "pair.toml")


def _closed_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_bad_file_and_wrong_uri_count_are_refused(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[mission]\nname = "x"\n[[steps]]\ntype = "arm"\n')
    assert main(["swarm", str(bad)]) == 2
    assert "no [[vehicles]]" in capsys.readouterr().err
    assert main(["swarm", PAIR, "--uri", "udp://127.0.0.1:1"]) == 2
    assert "1 URI(s) for 2 vehicle(s)" in capsys.readouterr().err


def test_unreachable_vehicles_refuse_the_swarm(tmp_path, capsys):
    uris = [f"udp://127.0.0.1:{_closed_port()}" for _ in range(2)]
    t0 = time.monotonic()
    code = main(["swarm", PAIR, "--uri", uris[0], "--uri", uris[1],
                 "--out", str(tmp_path)])
    out = capsys.readouterr()
    assert code == 2, out
    assert "could not connect" in out.err and time.monotonic() - t0 < 30.0
    assert (tmp_path / "swarm_pair_swarm_report.json").exists()


def test_mock_start_positions_from_a_swarm_file_and_from_start_options():
    import argparse

    import pytest

    from cfindi.mock.cli import _starts
    from cfindi.errors import ConfigError

    a = argparse.Namespace(mission=PAIR, start=None, count=1)
    assert _starts(a) == [(0.0, 0.4, 0.0), (0.0, -0.4, 0.0)] and a.count == 2  # NED -> ENU
    b = argparse.Namespace(mission=None, start=["0,0,0", "1,0.5,0"], count=1)
    assert _starts(b) == [(0.0, 0.0, 0.0), (1.0, 0.5, 0.0)] and b.count == 2
    with pytest.raises(ConfigError, match="X,Y,Z"):
        _starts(argparse.Namespace(mission=None, start=["1,2"], count=1))
    with pytest.raises(ConfigError, match="--count 3"):
        _starts(argparse.Namespace(mission=None, start=["0,0,0"], count=3))


def test_fly_refuses_a_swarm_file_and_names_cfindi_swarm(capsys):
    """`cfindi fly` takes one URI: a [[vehicles]] file is refused (exit 2) before any link
    opens (the URI here does not exist), with the command that flies it."""
    assert main(["fly", PAIR, "--uri", f"udp://127.0.0.1:{_closed_port()}"]) == 2
    err = capsys.readouterr().err
    assert "swarm mission" in err and f"cfindi swarm {PAIR}" in err


def test_a_link_lost_in_preflight_refuses_the_swarm_nothing_flown(world_mocks, tmp_path):
    """Regression: a vehicle whose link died between connect and the preflight's position
    read ended the swarm as "error" (LinkError traceback); it is a refusal (nothing flown)."""
    from cfindi.swarm import SwarmRunner, load_swarm_mission

    sm = load_swarm_mission(PAIR)
    mocks = world_mocks(sm)
    run = SwarmRunner(sm, uris=[m.uri for m in mocks], out_dir=tmp_path)
    seen = []

    def on(name, p):  # the budget lines come after every connect, before the position reads
        if isinstance(p, str) and p.startswith("link ") and not seen:
            seen.append(p)
            mocks[1].stop()  # b's mock goes away: its link is lost
    run.progress.connect(on)
    rep = run.run()
    assert rep.status == "refused" and "nothing flown" in rep.reason, rep.lines()
    assert rep.vehicles == {} or all(r.status != "completed" for r in rep.vehicles.values())
