"""What cfclient and cflib helpers use right after connecting, the CLI, and run-time disturbances."""
from __future__ import annotations

import subprocess
import sys
import threading

import pytest
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.mem import MemoryElement, Poly4D

from tests.mock.conftest import DEADLINE_S, on_board, set_and_wait, wait_until
from tests.mock.test_setpoints import _stream, _truth


def _first_sample(cf, conf: LogConfig, m=None) -> dict:
    got: list[dict] = []
    ev = threading.Event()
    conf.data_received_cb.add_callback(lambda ts, d, c: (got.append(dict(d)), ev.set()))
    cf.log.add_config(conf)
    conf.start()
    if m is not None:
        assert wait_until(lambda: conf.started)
        m.advance(0.2)
    assert ev.wait(DEADLINE_S)
    conf.stop()
    return got[0]


def test_cfclient_blocks_and_params(mock_factory, cflib_connect):
    m = mock_factory()
    cf = cflib_connect(m)
    bat = LogConfig("Battery", 1000)
    bat.add_variable("pm.vbat", "float")
    bat.add_variable("pm.state", "int8_t")
    pose = LogConfig("Pose", 40)
    for n in ("x", "y", "z", "roll", "pitch", "yaw"):
        pose.add_variable(f"stateEstimate.{n}", "float")
    motors = LogConfig("Motors", 100)
    motors.add_variable("stabilizer.thrust", "uint16_t")
    for i in range(1, 5):
        motors.add_variable(f"motor.m{i}")
    motors.add_variable("sys.canfly")
    motors.add_variable("supervisor.info")
    b = _first_sample(cf, bat)
    assert 3.9 < b["pm.vbat"] <= 4.2 and b["pm.state"] == 0
    p = _first_sample(cf, pose)
    assert abs(p["stateEstimate.z"]) < 0.03
    mo = _first_sample(cf, motors)
    assert mo["sys.canfly"] == 1 and mo["supervisor.info"] & (1 << 3)
    for name in ("deck.bcZRanger", "deck.bcZRanger2", "deck.bcFlow", "deck.bcLighthouse4",
                 "deck.bcLoco", "deck.bcDWM1000", "firmware.modified", "commander.enHighLevel"):
        assert cf.param.get_value(name) in ("0", "1")
    assert cf.param.get_value("deck.bcFlow2") == "1"  # a positioning deck: take-off enabled
    set_and_wait(cf, m, "commander.enHighLevel", 1)  # what cfclient's take-off button writes


def test_kalman_reset_and_variances(mock_factory, cflib_connect):
    """What cflib's utils.reset_estimator uses: kalman.resetEstimation (reads back 0 after the
    reset, as the firmware clears it) and small, stable kalman.varPX/PY/PZ."""
    m = mock_factory()
    cf = cflib_connect(m)
    set_and_wait(cf, m, "kalman.resetEstimation", "1", expect=0)  # the reset clears it
    conf = LogConfig("var", 10)
    for n in ("kalman.varPX", "kalman.varPY", "kalman.varPZ"):
        conf.add_variable(n, "float")
    d = _first_sample(cf, conf)
    assert all(0.0 < d[n] < 1e-3 for n in d)  # cflib waits for max - min < 0.001


def test_trajectory_upload_and_run(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=41, controller=3)
    cf = cflib_connect(m)
    mems = cf.mem.get_mems(MemoryElement.TYPE_TRAJ)
    assert len(mems) == 1
    # one 2 s piece: x(t) = 0.05 t^2 (0.2 m at the end), y = 0, z = 0.5 m, yaw 0
    poly = Poly4D.Poly
    piece = Poly4D(2.0, poly([0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0]),
                   poly([0.0] * 8), poly([0.5] + [0.0] * 7), poly([0.0] * 8))
    mems[0].trajectory = [piece]
    done = threading.Event()
    mems[0].write_data(lambda *a: done.set(), write_failed_cb=lambda *a: done.set())
    assert done.wait(5)
    cf.high_level_commander.define_trajectory(1, 0, 1)
    cf.high_level_commander.takeoff(0.5, 1.5)
    m.advance(2.5)
    cf.high_level_commander.start_trajectory(1, 1.0, relative_position=False)
    m.advance(2.0)
    assert _truth(m)["x"] > 0.05  # moving along the uploaded polynomial
    m.advance(4.0)  # the fw INDI ignores velocity feed-forward: it converges after the end
    t = _truth(m)
    assert t["x"] == pytest.approx(0.2, abs=0.03) and t["z"] == pytest.approx(0.5, abs=0.05)


def test_wind_and_gust_push_the_vehicle(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=42, controller=3)
    cf = cflib_connect(m)
    send = lambda: cf.commander.send_position_setpoint(0, 0, 0.5, 0)  # noqa: E731
    _stream(m, send, 3.0)
    # cflib queues the writes on its param thread: the stepped clock must not run before the
    # gust has started on board (CI once stepped first: vy 0.041 < 0.05)
    for name, value in (("sim.gustY", 4.0), ("sim.gustDur", 1.0), ("sim.gustGo", 1)):
        set_and_wait(cf, m, name, value)
    t = _stream(m, send, 0.5)
    assert t["vy"] > 0.05  # pushed toward +y (firmware world) by the gust (seed 42: 0.107)
    t = _stream(m, send, 4.0)
    assert abs(t["y"]) < 0.05  # and back
    assert on_board(m, "sim.gustGo") == 0
    assert wait_until(lambda: cf.param.get_value("sim.gustGo") == "0")  # pushed to the client


def test_console_text_is_ascii(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=43)
    cf = cflib_connect(m)
    text: list[str] = []
    cf.console.receivedChar.add_callback(text.append)
    set_and_wait(cf, m, "stabilizer.stop", 1)
    m.advance(0.2)
    assert wait_until(lambda: "LOCKED" in "".join(text))


def test_cli_mock_runs_and_exits(tmp_path):
    """``python -m cfindi.mock --count 2``: two vehicles, both reachable by unmodified cflib (each
    answers a full connect and counts its own datagrams), and a clean exit on SIGINT."""
    import re
    import signal

    from tests.mock.conftest import close, connect

    p = subprocess.Popen([sys.executable, "-m", "cfindi.mock", "--port", "0", "--count", "2",
                          "--duration", "120"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    try:
        uris = [p.stdout.readline().strip() for _ in range(2)]
        assert all(u.startswith("udp://127.0.0.1:") for u in uris) and uris[0] != uris[1], uris
        for k, uri in enumerate(uris):
            cf = connect(uri, str(tmp_path / f"cache{k}"), timeout=20.0)
            assert cf.param.get_value("stabilizer.controller") is not None
            close(cf)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    for uri in uris:  # each instance served its own client (a connect is hundreds of datagrams)
        m = re.search(re.escape(uri) + r": rx (\d+) tx (\d+)", err)
        assert m and int(m.group(1)) > 50 and int(m.group(2)) > 50, err
    from cfindi.mock.__main__ import main

    assert main(["--loss-in", "2"]) == 2  # bad fault value: clear error, exit code 2


def test_position_hl_commander_like_cfclient_takeoff(mock_factory, cflib_connect):
    """cfclient's take-off button: kalman.resetEstimation = 1, then PositionHlCommander."""
    from cflib.positioning.position_hl_commander import PositionHlCommander

    m = mock_factory(speed=2.0, seed=44)  # 2x real time: cflib's wall-clock sleeps are shorter
    cf = cflib_connect(m)
    set_and_wait(cf, m, "kalman.resetEstimation", "1", expect=0)  # before the take-off
    pc = PositionHlCommander(cf, default_velocity=1.0, default_height=0.5,
                             controller=PositionHlCommander.CONTROLLER_PID)
    pc.take_off()
    assert wait_until(lambda: _truth(m)["z"] > 0.4)
    pc.go_to(0.5, 0.0)
    assert wait_until(lambda: abs(_truth(m)["x"] - 0.5) < 0.05)
    pc.land()
    assert wait_until(lambda: _truth(m)["z"] < 0.03 and m.read(lambda v: v.pwm) == [0] * 4)
    assert cf.param.get_value("stabilizer.controller") == "1"
