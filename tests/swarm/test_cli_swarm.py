"""`cfindi swarm`: refusals are exit code 2 and nothing is flown."""
from __future__ import annotations

import socket
import time

from cfindi.cli.main import main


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
    assert main(["swarm", "missions/swarm_pair.toml", "--uri", "udp://127.0.0.1:1"]) == 2
    assert "1 URI(s) for 2 vehicle(s)" in capsys.readouterr().err


def test_unreachable_vehicles_refuse_the_swarm(tmp_path, capsys):
    uris = [f"udp://127.0.0.1:{_closed_port()}" for _ in range(2)]
    t0 = time.monotonic()
    code = main(["swarm", "missions/swarm_pair.toml", "--uri", uris[0], "--uri", uris[1],
                 "--out", str(tmp_path)])
    out = capsys.readouterr()
    assert code == 2, out
    assert "could not connect" in out.err and time.monotonic() - t0 < 30.0
    assert (tmp_path / "swarm_pair_swarm_report.json").exists()
