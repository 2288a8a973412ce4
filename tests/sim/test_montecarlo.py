"""Chunked Monte Carlo: per-vehicle seeds make the numbers independent of chunking and of the
executor (in process or Dask); a Dask worker killed mid-run costs only its chunk."""
from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

from cfindi.cli.main import main
from cfindi.errors import ConfigError
from cfindi.params import load_vehicle
from cfindi.sim import montecarlo as mc


def _equal(a, b) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True), k


def test_chunking_does_not_change_results():
    spec = mc.MonteCarloSpec(load_vehicle("thesis"), n=26, seed=4, duration=6.0)
    one, info = mc.run(spec, chunk=26)
    small, info7 = mc.run(spec, chunk=7)
    _equal(one, small)
    assert info["chunks"] == 1 and info7["chunks"] == 4
    # the draws: uniform within +-20 %, different per vehicle; every vehicle takes the 1 m step
    for k in ("mass_factor", "inertia_factor", "thrust_factor"):
        assert np.all((one[k] >= 0.8) & (one[k] <= 1.2)) and np.std(one[k]) > 0.05
    assert np.all(one["status"] == 0)
    assert np.all(one["final_position_error_m"] < 0.05)      # settled at the step target
    assert np.all(one["max_position_error_m"] > 0.9)         # the step itself (1 m) was seen
    other, _ = mc.run(mc.MonteCarloSpec(load_vehicle("thesis"), n=26, seed=5, duration=0.5))
    assert not np.array_equal(other["mass_factor"], one["mass_factor"])  # the seed matters


def test_chunk_memory_is_bounded_by_sub_batches_with_the_same_results(monkeypatch):
    # a chunk larger than MAX_BATCH runs as several simulate() calls of at most MAX_BATCH
    # vehicles (bounded log memory); the per-vehicle numbers do not change
    spec = mc.MonteCarloSpec(load_vehicle("thesis"), n=19, seed=2, duration=1.5)
    whole = mc.run_chunk(spec, 0, 19)
    sizes = []
    piece = mc._run_piece
    monkeypatch.setattr(mc, "_run_piece", lambda s, a, b: sizes.append(b - a) or piece(s, a, b))
    monkeypatch.setattr(mc, "MAX_BATCH", 5)
    split = mc.run_chunk(spec, 0, 19)
    assert sizes == [5, 5, 5, 4]
    whole.pop("wall_s"), split.pop("wall_s")
    _equal(whole, split)
    assert np.array_equal(split["ids"], np.arange(19))


def test_bad_specs_are_refused():
    v = load_vehicle("thesis")
    for kw in (dict(n=0), dict(n=3, seed=-1), dict(n=3, spread=1.5), dict(n=3, duration=0.0)):
        with pytest.raises(ConfigError):
            mc.MonteCarloSpec(v, **kw)
    with pytest.raises(ConfigError):
        mc.chunks(10, 0)
    assert main(["sim", "montecarlo", "--n", "0", "--chunk", "5", "--out", "/tmp/none"]) == 2


def test_cli_chunked_run_writes_per_vehicle_results(tmp_path, capsys):
    rc = main(["sim", "montecarlo", "--n", "9", "--chunk", "4", "--duration", "1.5",
               "--out", str(tmp_path), "--json"])
    assert rc == 0
    res = np.load(tmp_path / "montecarlo_vehicles.npz")
    assert res["status"].shape == (9,)
    direct, _ = mc.run(mc.MonteCarloSpec(load_vehicle("thesis"), n=9, duration=1.5), chunk=9)
    assert np.array_equal(res["rms_tracking_error_m"], direct["rms_tracking_error_m"])
    assert "montecarlo: 3/3 chunks" in capsys.readouterr().err


def test_dask_local_cluster_survives_a_killed_worker(tmp_path, capsys):
    import distributed
    from cfindi.sim import montecarlo_dask as md

    spec = mc.MonteCarloSpec(load_vehicle("thesis"), n=480, seed=1, duration=3.0)
    parts = mc.chunks(spec.n, 120)
    ref = mc._merge([mc.run_chunk(spec, *p) for p in parts], spec.n)
    with md.local_cluster(2) as cluster, distributed.Client(cluster) as client:
        client.wait_for_workers(2, timeout=120)
        out: dict = {}
        progress = []
        th = threading.Thread(target=lambda: out.update(parts=md.run_chunks(
            mc.run_chunk, spec, parts, None, client=client, progress=lambda d, n: progress.append(d))))
        th.start()
        deadline = time.monotonic() + 120
        busy = {}
        while not busy and time.monotonic() < deadline and th.is_alive():
            busy = {w: ks for w, ks in client.processing().items() if ks}
            time.sleep(0.01)
        assert busy and th.is_alive(), "no chunk was running to kill a worker under"
        victim = next(iter(busy))
        pid = client.run(os.getpid, workers=[victim])[victim]
        os.kill(pid, signal.SIGKILL)  # a worker process this test's cluster started
        th.join(timeout=300)
        assert not th.is_alive()
        assert victim not in client.scheduler_info()["workers"]  # that worker is gone
        # the CLI on an existing scheduler (by address) gives the in-process numbers too
        rc = main(["sim", "montecarlo", "--n", "12", "--chunk", "5", "--duration", "1.0",
                   "--dask", cluster.scheduler_address, "--out", str(tmp_path)])
        assert rc == 0 and "montecarlo: 3/3 chunks" in capsys.readouterr().err
        cli = dict(np.load(tmp_path / "montecarlo_vehicles.npz"))
        direct, _ = mc.run(mc.MonteCarloSpec(load_vehicle("thesis"), n=12, duration=1.0),
                           chunk=12)
        _equal(cli, direct)
    assert progress[-1] == len(parts)
    _equal(mc._merge(out["parts"], spec.n), ref)


def test_results_match_the_libm_box_muller_monte_carlo_to_rounding():
    # The counter noise's cos/sin(2 pi u2) is computed by an exact reduction + fdlibm kernels
    # (sensors._cos_sin_2pi) instead of libm sin/cos of the rounded 2 pi u2. Reference: the same
    # spec run by the tree before that change (commit a84f3da, libm calls), saved in tests/sim/data.
    from pathlib import Path

    ref = np.load(Path(__file__).parent / "data" / "montecarlo_before_fast_sincos.npz")
    spec = mc.MonteCarloSpec(load_vehicle("thesis"), n=24, seed=11, duration=3.0)
    now, _ = mc.run(spec, chunk=24)
    for k in ("mass_factor", "inertia_factor", "thrust_factor", "status", "status_time"):
        assert np.array_equal(now[k], ref[k], equal_nan=True), k  # draws and outcomes: same bits
    for k in ("final_position_error_m", "max_position_error_m", "rms_tracking_error_m"):
        assert np.allclose(now[k], ref[k], rtol=1e-10, atol=0.0), k  # measured: <= 5e-13 rel.
    assert np.all(now["final_position_error_m"] > 0.1)  # 3 s: still settling from the 1 m step
