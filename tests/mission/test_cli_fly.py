"""`cfindi fly` end to end: refusals before anything is sent, exit codes, and a SIGKILL mid-flight
leaves a readable flight log."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cfindi.cli.main import main
from cfindi.logs import read_log

ROOT = Path(__file__).resolve().parents[2]


def test_mission_with_an_error_is_refused_before_anything_is_sent(mocks, tmp_path, capsys):
    m = mocks()
    bad = tmp_path / "bad.toml"
    bad.write_text((ROOT / "missions" / "hover.toml").read_text().replace("height = 0.5", "height = -0.5"))
    assert main(["fly", str(bad), "--uri", m.uri, "--out", str(tmp_path)]) == 2
    assert "height" in capsys.readouterr().err
    assert m.server.rx_count == 0  # not even a connection attempt


def test_unsafe_parameter_file_is_refused_after_connect_before_any_write(mocks, tmp_path, capsys):
    m = mocks()
    params = tmp_path / "unsafe.toml"
    params.write_text('"ctrlINDI.g1_p" = -0.006\n"ctrlINDI.g1_q" = 0.005\n')
    mission = tmp_path / "m.toml"
    mission.write_text(f'[mission]\nname = "m"\nmode = "onboard"\nparams = "{params.name}"\n\n'
                       '[[steps]]\ntype = "arm"\n[[steps]]\ntype = "takeoff"\nheight = 0.5\n'
                       '[[steps]]\ntype = "land"\n')
    g1q = m.server.call(lambda: m.core.params.get("ctrlINDI.g1_q"))
    assert main(["fly", str(mission), "--uri", m.uri, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "ctrlINDI.g1_p" in err and "unsafe" in err
    assert m.server.rx_count > 0  # it did connect (TOC needed for the check) ...
    assert m.server.call(lambda: m.core.params.get("ctrlINDI.g1_q")) == g1q  # ... wrote nothing
    assert m.read(lambda v: max(v.pwm)) == 0


@pytest.mark.realtime  # a `cfindi fly` process against the real-time mock, signals on wall time
def test_sigkill_mid_flight_leaves_a_readable_log(mocks, tmp_path):
    m = mocks()
    out = tmp_path / "out"
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    proc = subprocess.Popen([sys.executable, "-m", "cfindi.cli.main", "fly",
                             str(ROOT / "missions" / "hover.toml"), "--uri", m.uri,
                             "--mode", "offboard", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env)
    csv = out / "hover_offboard.csv"
    try:
        deadline = time.monotonic() + 60.0
        rows = 0
        while time.monotonic() < deadline and rows < 300:  # ~3 s of 100 Hz flight on disk
            if csv.exists():
                rows = csv.read_text().count("\n")
            proc.wait(timeout=0.2) if proc.poll() is not None else time.sleep(0.2)
        assert rows >= 300, proc.stdout.read().decode()[-2000:] if proc.poll() is not None else rows
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    log = read_log(csv)
    assert len(log) >= 200
    assert log.truncated  # the sidecar was never finalised: the reader says so
    assert "stateEstimate.z" in log and "host.ref_d" in log


@pytest.mark.realtime  # a `cfindi fly` process against the real-time mock, signals on wall time
def test_ctrl_c_lands_and_exits_1(mocks, tmp_path):
    import json

    m = mocks()
    out = tmp_path / "out"
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    mission = tmp_path / "hover.toml"
    mission.write_text('[mission]\nname = "hover"\n[[steps]]\ntype = "arm"\n[[steps]]\n'
                       'type = "takeoff"\nheight = 0.5\nduration = 1.0\n[[steps]]\n'
                       'type = "hover"\nduration = 20.0\n[[steps]]\ntype = "land"\nduration = 1.0\n')
    proc = subprocess.Popen([sys.executable, "-m", "cfindi.cli.main", "fly",
                             str(mission), "--uri", m.uri,
                             "--mode", "onboard", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env)
    csv = out / "hover_onboard.csv"
    try:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and proc.poll() is None:
            if csv.exists() and csv.read_text().count("\n") > 250:  # ~2.5 s: airborne
                break
            time.sleep(0.2)
        assert m.read(lambda v: -float(v.x[0, 2])) > 0.3, "not airborne when interrupted"
        proc.send_signal(signal.SIGINT)
        text = proc.communicate(timeout=30)[0].decode()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, text[-1500:]
    assert "Ctrl-C: landing" in text and "land (cancel)" in text
    rep = json.loads((out / "hover_onboard_report.json").read_text())
    assert rep["status"] == "cancelled"
    assert m.read(lambda v: -float(v.x[0, 2])) < 0.05 and m.read(lambda v: max(v.pwm)) == 0


def test_unreachable_vehicle_is_one_clear_line_and_exit_2(tmp_path, capsys):
    """Regression (issue 13 item 10): the LinkError of an unreachable vehicle was printed as a
    Python traceback before the summary (exit 1). Now: one error line on stderr, exit 2
    (nothing flown), the traceback in the command's log file."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "out"
    rc = main(["fly", str(ROOT / "missions" / "hover.toml"), "--uri", f"udp://127.0.0.1:{port}",
               "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "refused: nothing flown" in lines[0], err
    assert "Traceback" in (out / "fly.log").read_text()  # the details are kept


def test_mode_from_the_command_line_supplies_a_missing_mode(tmp_path):
    """A mission without a mode is refused, unless the caller names the mode explicitly."""
    from cfindi.errors import ConfigError
    from cfindi.mission.spec import load_mission

    p = tmp_path / "m.toml"
    p.write_text('[[steps]]\ntype = "arm"\n[[steps]]\ntype = "takeoff"\nheight = 0.5\n'
                 '[[steps]]\ntype = "land"\n')
    with pytest.raises(ConfigError, match="no \\[mission\\] table"):
        load_mission(p)
    assert load_mission(p, mode="onboard").mode == "onboard"
