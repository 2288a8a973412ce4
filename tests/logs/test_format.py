"""cfindi log format: round trip, sparse rows, sidecar, bad files, crash safety."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from cfindi.errors import LogFormatError
from cfindi.logs import LogBlock, LogMeta, LogWriter, read_log, sidecar_path, write_log


def _meta() -> LogMeta:
    return LogMeta(source="sim", vehicle={"name": "cf21", "mass": 0.029},
                   controller={"name": "indi", "form": "firmware"},
                   params={"ctrlINDI.g1_p": 0.0066146, "ctrlINDI.act_dyn_p": 0.03149},
                   blocks=[LogBlock("imu", 2.0, ("gyro.x", "acc.z"))], rate_hz=500.0,
                   firmware="2026.08 (mock)")


def test_round_trip_values_units_and_sidecar(tmp_path):
    rng = np.random.default_rng(1)
    t = np.arange(1000) * 0.002
    gx = rng.normal(size=t.size) * 50.0
    az = 1.0 + rng.normal(size=t.size) * 1e-3
    p = write_log(tmp_path / "f.csv", t, {"gyro.x": gx, "acc.z": az}, _meta())
    log = read_log(p)
    assert log.kind == "cfindi" and not log.truncated
    np.testing.assert_allclose(log.time, t, atol=1e-9)
    np.testing.assert_allclose(log["gyro.x"], gx, rtol=1e-9)
    assert log.meta.params["ctrlINDI.g1_p"] == 0.0066146
    assert log.meta.vehicle["name"] == "cf21" and log.meta.blocks[0].period_ms == 2.0
    assert log.meta.units["gyro.x"] == "deg/s" and log.meta.units["time"] == "s"
    side = json.loads(sidecar_path(p).read_text())
    assert side["complete"] is True and side["n_samples"] == 1000
    assert side["columns"] == ["time", "gyro.x", "acc.z"]
    assert abs(log.rate_hz - 500.0) < 1e-9


def test_sparse_rows_and_uniform_resampling(tmp_path):
    with LogWriter(tmp_path / "s.csv", ["a", "b"]) as w:
        for k in range(200):
            row = {"a": float(k)}
            if k % 2 == 0:
                row["b"] = 2.0 * k
            w.append(k * 0.01, row)
        w.add_event(1.0, "mass_attach", mass_kg=0.005)
    log = read_log(tmp_path / "s.csv")
    assert np.isnan(log["b"][1]) and log["b"][2] == 4.0
    tb, vb = log.series("b")
    assert tb.size == 100
    t, X = log.uniform(["a", "b"], rate_hz=100.0)
    np.testing.assert_allclose(X[:, 1], 2.0 * X[:, 0], atol=1e-9)  # b interpolated where absent
    assert log.events("mass_attach")[0]["mass_kg"] == 0.005


def test_event_after_close_keeps_the_log_complete(tmp_path):
    # an interactive session's last state change can arrive after its recorder closed the log
    with LogWriter(tmp_path / "e.csv", ["a"]) as w:
        w.append(0.0, {"a": 1.0})
    w.add_event(0.5, "state", text="closed")
    side = json.loads(sidecar_path(tmp_path / "e.csv").read_text())
    assert side["complete"] is True and side["events"][-1]["text"] == "closed"
    assert not read_log(tmp_path / "e.csv").truncated


def test_missing_and_empty_columns_are_named(tmp_path):
    write_log(tmp_path / "m.csv", np.arange(5) * 0.1, {"a": np.ones(5), "b": np.full(5, np.nan)})
    log = read_log(tmp_path / "m.csv")
    with pytest.raises(LogFormatError,
                       match=r"missing columns: gyro\.z.*without a single finite value: b"):
        log.require(["a", "gyro.z", "b"], purpose="effectiveness")


@pytest.mark.parametrize("content, match", [
    ("", "empty"),
    ("x,y\n1,2\n", "first column"),
    ("time,a\n0,1\n1,oops\n2,3\n", "non-numeric"),
    ("time,a\n0,1\n1,2,3\n2,3\n", "fields"),
    ("time,a\n0,1\n0,2\n", "strictly increasing"),
])
def test_bad_csv_files(tmp_path, content, match):
    p = tmp_path / "bad.csv"
    p.write_text(content)
    with pytest.raises(LogFormatError, match=match):
        read_log(p)


def test_writer_rejects_bad_input(tmp_path):
    with LogWriter(tmp_path / "w.csv", ["a"]) as w:
        w.append(1.0, {"a": 1.0})
        w.append(2.0, {"a": 1.0})                     # row 1.0 is now on its way to the file
        with pytest.raises(LogFormatError, match="arrived after"):
            w.append(0.5, {"a": 1.0})
        with pytest.raises(LogFormatError, match="not a column"):
            w.append(2.0, {"zz": 1.0})
        with pytest.raises(LogFormatError, match="non-numeric"):
            w.append(3.0, {"a": "x"})
    with pytest.raises(LogFormatError, match="duplicate"):
        LogWriter(tmp_path / "d.csv", ["a", "a"])
    with pytest.raises(LogFormatError, match="length of time"):
        write_log(tmp_path / "l.csv", np.arange(3.0), {"a": np.arange(4.0)})


def test_partial_last_row_is_dropped(tmp_path):
    p = tmp_path / "p.csv"
    p.write_text("time,a,b\n0.0,1,2\n0.1,3,4\n0.2,5")
    log = read_log(p)
    assert len(log) == 2 and log.truncated


def test_killed_writer_leaves_a_readable_log(tmp_path):
    """SIGKILL a process that is writing: every row written > 1 s before the kill is on disk."""
    path = tmp_path / "crash.csv"
    code = textwrap.dedent(f"""
        import sys, time
        from cfindi.logs import LogWriter
        w = LogWriter({str(path)!r}, ["a"], flush_interval_s=0.2)
        k, t0, reported = 0, time.monotonic(), 0
        while True:
            w.append(k * 0.002, {{"a": float(k)}})
            k += 1
            if time.monotonic() - t0 > 1.5 * (reported + 1):
                reported += 1
                print(k, flush=True)       # rows written so far
            if k % 50 == 0:
                time.sleep(0.001)          # pace the writer (not synchronisation)
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        first = int(proc.stdout.readline())    # blocks until ~1.5 s of writing happened
        second = int(proc.stdout.readline())   # ~1.5 s later: `first` rows are > 1 s old
    finally:
        proc.kill()
        proc.wait(timeout=10)
    log = read_log(path)
    assert log.truncated                      # sidecar never marked complete
    assert len(log) >= first and second >= first
    np.testing.assert_array_equal(log["a"], np.arange(len(log), dtype=float))


def test_blocks_at_the_same_tick_merge_and_reordering(tmp_path):
    """Two log blocks sampled at the same firmware tick share one row; within the reorder
    window rows may arrive out of order; older rows than the written ones are refused."""
    import threading

    with LogWriter(tmp_path / "m.csv", ["a", "b"], reorder_window_s=0.05) as w:
        w.append(0.01, {"a": 1.0})
        w.append(0.01, {"b": 2.0})            # same tick, other block
        w.append(0.03, {"a": 3.0})
        w.append(0.02, {"b": 4.0})            # late by 10 ms: inside the window
        w.append(0.20, {"a": 5.0})            # pushes 0.01..0.03 to the file
        with pytest.raises(LogFormatError, match="arrived after"):
            w.append(0.015, {"b": 6.0})
    log = read_log(tmp_path / "m.csv")
    np.testing.assert_allclose(log.time, [0.01, 0.02, 0.03, 0.20])
    np.testing.assert_array_equal(np.nan_to_num(log["a"], nan=-1), [1, -1, 3, 5])
    np.testing.assert_array_equal(np.nan_to_num(log["b"], nan=-1), [2, 4, -1, -1])
    # two threads (two block callbacks) appending the same ticks
    w = LogWriter(tmp_path / "thr.csv", ["a", "b"], reorder_window_s=10.0)
    go = threading.Event()

    def feed(col):
        go.wait(5.0)
        for k in range(500):
            w.append(k * 0.01, {col: float(k)})

    th = [threading.Thread(target=feed, args=(c,)) for c in "ab"]
    for x in th:
        x.start()
    go.set()
    for x in th:
        x.join(10.0)
    w.close()
    log = read_log(tmp_path / "thr.csv")
    assert len(log) == 500
    np.testing.assert_array_equal(log["a"], log["b"])
