"""Smoke test of `cfindi bench montecarlo` on a tiny case (structure and consistency only; speed
figures are never asserted in tests)."""
from __future__ import annotations

import json

from cfindi.cli.main import main


def test_bench_montecarlo_small_case(tmp_path, capsys):
    out = tmp_path / "mc.json"
    rc = main(["bench", "montecarlo", "--mc-n", "48", "--mc-duration", "0.4", "--mc-chunk", "16",
               "--mc-workers", "2", "--mc-smoke", "--out", str(out)])
    assert rc == 0
    rep = json.loads(out.read_text())
    assert "not meaningful" in rep["smoke"]  # a smoke report says its figures mean nothing
    assert rep["n"] == 48 and rep["vehicle_steps"] == 48 * 400
    for name in ("in_process_1_thread", "in_process_all_threads", "dask"):
        r = rep[name]
        assert r["identical_to_in_process"] is True  # same numbers on every executor
        assert r["wall_s"] > 0 and r["vehicle_steps_per_s"] > 0
        # the full case's estimate is this run's wall time scaled by the step count
        ratio = r["estimated_full_case_wall_s"] / r["wall_s"]
        assert abs(ratio - 1e10 / (48 * 400)) < 1e-6 * ratio
        assert r["peak_rss_mb_this_process"] > 0
        assert r["cpu_s"] > 0 and r["vehicle_steps_per_cpu_s"] > 0
    assert rep["dask"]["workers"] == 2 and len(rep["dask"]["worker_peak_rss_mb"]) == 2
    assert rep["scaling_efficiency"] > 0 and rep["cpu_efficiency"] > 0
    err = capsys.readouterr().err
    for name in ("in_process_1_thread", "dask"):  # progress per execution on stderr
        assert f"montecarlo {name}: 3/3 chunks" in err


def test_bench_montecarlo_chosen_executions_shorter_baseline_and_json_per_execution(
        tmp_path, capsys):
    # only the chosen executions run, in the given order; the one-thread baseline runs the first
    # 16 of the 40 vehicles and is compared with the same vehicles of the first execution; each
    # execution's JSON and a per-chunk progress JSON are written as the run goes
    out, jd = tmp_path / "mc.json", tmp_path / "runs"
    rc = main(["bench", "montecarlo", "--mc-n", "40", "--mc-duration", "0.3", "--mc-chunk", "8",
               "--mc-runs", "all_threads,one_thread", "--mc-baseline-n", "16", "--mc-smoke",
               "--mc-json-dir", str(jd), "--out", str(out)])
    assert rc == 0
    rep = json.loads(out.read_text())
    assert rep["executions"] == ["in_process_all_threads", "in_process_1_thread"]
    assert "dask" not in rep and rep["scaling_efficiency"] is None
    one, allt = rep["in_process_1_thread"], rep["in_process_all_threads"]
    assert one["n"] == 16 and one["vehicle_steps"] == 16 * 300 and allt["n"] == 40
    assert one["compared_with"] == "in_process_all_threads" and one["vehicles_compared"] == 16
    assert one["identical_to_in_process"] is True
    assert "first 16 of the 40" in rep["baseline_note"]
    for name, r in (("in_process_1_thread", one), ("in_process_all_threads", allt)):
        saved = json.loads((jd / f"montecarlo_{name}.json").read_text())
        assert saved["vehicle_steps_per_cpu_s"] == r["vehicle_steps_per_cpu_s"]
        prog = json.loads((jd / f"montecarlo_{name}.progress.json").read_text())
        assert prog["chunks_done"] == prog["chunks"] == (2 if name == "in_process_1_thread" else 5)
        assert prog["vehicles_done"] == r["n"] and prog["cpu_s"] > 0
    err = capsys.readouterr().err
    assert "montecarlo in_process_1_thread: 2/2 chunks" in err
    assert "montecarlo dask" not in err


def test_bench_montecarlo_refuses_unknown_executions(tmp_path):
    for bad in (["--mc-runs", "dask,gpu"], ["--mc-runs", "dask,dask"],
                ["--mc-n", "10", "--mc-baseline-n", "11"]):
        assert main(["bench", "montecarlo", "--mc-smoke", *bad, "--out",
                     str(tmp_path / "x.json")]) == 2
        assert not (tmp_path / "x.json").exists()


def _wait_gone(pid: int, deadline_s: float) -> bool:
    """True once process ``pid`` no longer exists (or is a reaped/zombie child), by a deadline."""
    import os
    import time

    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        try:
            with open(f"/proc/{pid}/stat") as fh:
                if fh.read().split(")")[-1].split()[0] == "Z":
                    return True
        except FileNotFoundError:
            return True
        time.sleep(0.05)
    return False


def test_an_interrupted_execution_leaves_no_stall_probe_running(monkeypatch):
    # regression: the probes of an execution run up to 24 h and are ended when it ends; an
    # execution that raised (or was interrupted) used to leave them running
    import pytest

    from cfindi.bench import sim_dask, stalls
    from cfindi.params import load_vehicle
    from cfindi.sim import montecarlo as mc

    started = []
    real_start = stalls.start_probe
    monkeypatch.setattr(stalls, "start_probe", lambda s: started.extend(real_start(s)) or started)

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(mc, "run", boom)
    spec = mc.MonteCarloSpec(load_vehicle("thesis"), n=4, duration=0.1)
    with pytest.raises(KeyboardInterrupt):
        sim_dask._execute("in_process_1_thread", spec, chunk=2, workers=1, address=None,
                          threads=1, slack=0.5, json_dir=None)
    assert started
    for p in started:
        p.wait(timeout=10)  # ended (not left for 24 h)


def test_a_stall_probe_ends_when_its_parent_exits(tmp_path):
    # a parent killed outright (SIGKILL, no cleanup) must not leave its probes behind
    import subprocess
    import sys

    code = ("import sys; from cfindi.bench import stalls; p = stalls.start_probe(600.0); "
            "print(p[0].pid, flush=True); import time; time.sleep(0.5); import os; os._exit(0)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, check=True).stdout
    pid = int(out.split()[0])
    assert _wait_gone(pid, 20.0), "the probe outlived its parent"
