"""Shared mock world: N instances know each other's true positions (separation is real)."""
from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from cflib.crazyflie.log import LogConfig

from cfindi.errors import ConfigError
from cfindi.fw import link_names as N
from cfindi.mock import start_many
from cfindi.mock.world import World
from tests.mock.conftest import DEADLINE_S, close, connect, wait_until


def test_world_records_the_true_minimum_and_its_pair():
    w = World(3)
    assert math.isinf(w.update(0, np.array([0.0, 0.0, 0.0]), 0.0))  # the others not placed yet
    w.update(1, np.array([1.0, 0.0, 0.0]), 0.0)
    assert w.update(2, np.array([0.0, 2.0, 0.0]), 0.0) == pytest.approx(2.0)
    w.update(1, np.array([0.3, 0.4, 0.0]), 1.5)  # 0.5 m from vehicle 0
    w.update(1, np.array([1.0, 1.0, 0.0]), 2.0)  # moves away again: the minimum is kept
    rec = w.min_separation
    assert rec.distance == pytest.approx(0.5) and rec.pair == (0, 1) and rec.t == 1.5
    assert w.nearest(1) == pytest.approx(math.sqrt(2.0))


def test_start_many_places_vehicles_and_refuses_bad_starts():
    with pytest.raises(ConfigError):
        start_many(2, base_port=0, speed="stepped", starts=[(0.0, 0.0, 0.0)])
    with pytest.raises(ConfigError):
        start_many(2, base_port=0, speed="stepped", starts=[(0.0, 0.0, 0.0), (math.nan, 0, 0)])


def test_two_mocks_share_a_world_seen_over_cflib():
    """Two stepped mocks at ENU (0,0,0) and (0.6,0.8,0): each one's sim.nearest is the true 1 m
    and the world's minimum is 1 m; a cflib client reads them as log variables."""
    mocks = start_many(2, base_port=0, speed="stepped", noise=0.0,
                       starts=[(0.0, 0.0, 0.0), (0.6, 0.8, 0.0)])
    try:
        assert mocks[0].world is mocks[1].world is not None
        for m in mocks:
            m.advance(0.05)
        assert mocks[0].read(lambda v: v.nearest) == pytest.approx(1.0, abs=1e-6)
        assert mocks[1].read(lambda v: v.nearest) == pytest.approx(1.0, abs=1e-6)
        truth = mocks[0].world.positions()  # NED of this project: (x, -y, -z) of ENU
        assert truth[1, :2] == pytest.approx([0.6, -0.8], abs=1e-6)
        cf = connect(mocks[1].uri)
        try:
            got: list[dict] = []
            ev = threading.Event()
            lc = LogConfig("world", period_in_ms=10)
            lc.add_variable(N.SIM_NEAREST, "float")
            lc.add_variable(N.SIM_MIN_SEP, "float")
            lc.data_received_cb.add_callback(lambda t, d, c: (got.append(d), ev.set()))
            cf.log.add_config(lc)
            lc.start()
            assert wait_until(lambda: lc.started)  # cflib's create + start replies are in
            mocks[1].advance(0.02)  # stepped: the sample is sent when sim time advances
            assert ev.wait(DEADLINE_S), "no log sample of the world variables"
            assert got[-1][N.SIM_NEAREST] == pytest.approx(1.0, abs=1e-5)
            assert got[-1][N.SIM_MIN_SEP] == pytest.approx(1.0, abs=1e-5)
        finally:
            close(cf, mocks[1])
    finally:
        for m in mocks:
            m.stop()


def test_a_lone_mock_reports_no_neighbour():
    (m,) = start_many(1, base_port=0, speed="stepped")
    try:
        m.advance(0.01)
        assert math.isinf(m.read(lambda v: v.nearest))
    finally:
        m.stop()


def test_a_shared_memory_world_spans_processes():
    """Mocks in two processes: the other process's vehicle is seen (separation is real across
    processes, so N vehicles need not share one interpreter)."""
    import os
    import subprocess
    import sys

    name = f"cfindi_test_{os.getpid()}"
    w = World(2, shm_name=name)
    try:
        w.place(0, np.array([0.0, 0.0, -0.5]))
        code = ("import numpy as np; from cfindi.mock.world import World; "
                f"w = World(2, shm_name={name!r}, create=False); "
                "print(w.update(1, np.array([0.3, 0.4, -0.5]), 1.0)); w.close()")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             timeout=60, env={**os.environ, "PYTHONPATH": os.getcwd()})
        assert out.returncode == 0, out.stderr
        assert float(out.stdout) == pytest.approx(0.5)  # the child saw vehicle 0 of this process
        assert w.update(0, np.array([0.0, 0.0, -0.5]), 1.001) == pytest.approx(0.5)
        assert w.positions()[1] == pytest.approx([0.3, 0.4, -0.5])
    finally:
        w.close()


def test_cfindi_mock_groups_share_one_world_across_processes():
    """`cfindi mock --count 4 --group-size 2`: two processes; the closest pair (vehicles 1 and 2)
    spans them, and both groups see its true 0.3 m."""
    import os
    import re
    import subprocess
    import sys

    starts = ["-1,1,0", "0,0,0", "0.3,0,0", "1,-1,0"]
    cmd = [sys.executable, "-m", "cfindi.cli.main", "mock", "--port", "0", "--count", "4",
           "--group-size", "2", "--duration", "1"]
    for s in starts:
        cmd.append(f"--start={s}")  # "=": a leading minus is not an option
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=90,
                         env={**os.environ, "PYTHONPATH": os.getcwd()})
    assert out.returncode == 0, out.stderr[-2000:]
    uris = [ln for ln in out.stdout.splitlines() if ln.startswith("udp://")]
    assert len(uris) == 4 and len(set(uris)) == 4
    seps = [float(x) for x in re.findall(r"true minimum separation ([0-9.]+) m", out.stderr)]
    assert seps == [pytest.approx(0.3, abs=1e-3)] * 2, out.stderr[-2000:]
