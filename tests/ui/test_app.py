"""Entry points: `cfindi gui` starts, connects to an embedded mock, closes cleanly; the gui bench
runs and reports every figure (values are not timed here: benchmarks live in `cfindi bench`)."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest


@pytest.mark.realtime  # quits after 3 s of wall time: the connect must fit (GUI, own-process mock)
def test_cfindi_gui_with_embedded_mock_quits_cleanly(tmp_path):
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen", CFINDI_CACHE=str(tmp_path))
    p = subprocess.run([sys.executable, "-m", "cfindi.cli.main", "gui", "--mock", "--quit-after", "3"],
                       capture_output=True, text=True, timeout=60, env=env, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "Traceback" not in p.stderr and "Fatal" not in p.stderr, p.stderr[-2000:]
    # it really connected: cflib fetched both TOCs from the embedded mock and cached them
    # (log and param TOC, keyed by their CRCs) in the GUI's cache directory
    cached = sorted((tmp_path / "toc").glob("*.json"))
    assert len(cached) == 2, cached
    tocs = [json.loads(f.read_text()) for f in cached]
    groups = set().union(*(t.keys() for t in tocs))
    assert {"stateEstimate", "ctrlINDI", "stabilizer"} <= groups, groups


@pytest.mark.parametrize("source", ["synthetic", "mock"])
def test_bench_gui_reports_its_figures(tmp_path, source):
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen", CFINDI_CACHE=str(tmp_path))
    out = tmp_path / "gui.json"
    p = subprocess.run([sys.executable, "-m", "cfindi.cli.main", "bench", "gui", "--gui-duration", "0.5",
                        "--gui-source", source, "--out", str(out)],
                       capture_output=True, text=True, timeout=60, env=env)
    assert p.returncode == 0, p.stderr[-2000:]
    r = json.loads(out.read_text())
    assert r["curves"] == 12 and r["plots"] == 4 and r["target_fps"] == 30.0
    assert r["source"] == source
    assert r["fps_painted_min_plot"] > 0 and r["samples_per_s_achieved"] > 0
    for k in ("ui_block_max_ms", "ui_block_max_ms_excluding_machine_stalls", "redraw_tick_ms_p99",
              "data_age_at_paint_ms_p50", "pass", "machine"):
        assert k in r, k
