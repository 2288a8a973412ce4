"""The main job, end to end: the installed ``cfindi`` console script flies the demo mission on
the mock process in both INDI modes in real time and every criterion passes. (``dev.py test``
runs this on the wheel installed in a fresh venv: CI's evidence that the installed demo works.)"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest


@pytest.mark.realtime
def test_installed_cfindi_demo_flies_both_modes_and_meets_every_criterion(tmp_path):
    """Limits: the demo's own criteria (docs/link-missions.md); wall time ~80 s idle, 240 s
    allowed (it flies two ~35 s missions in real time on mock processes)."""
    script = Path(sys.executable).with_name("cfindi")
    assert script.exists(), f"no console script next to {sys.executable}"
    out = tmp_path / "demo"
    proc = subprocess.run([str(script), "demo", "--out", str(out)], capture_output=True,
                          text=True, timeout=240)
    tail = (proc.stdout + proc.stderr)[-3000:]
    assert proc.returncode == 0, tail
    report = json.loads((out / "demo_report.json").read_text())
    assert set(report["modes"]) == {"onboard", "offboard"}, report["modes"].keys()
    for mode, rep in report["modes"].items():
        failed = [c for c in rep["criteria"] if not c.get("passed")]
        assert rep["passed"] and rep["criteria"] and not failed, (mode, failed, tail)
        assert Path(rep["log"]).exists(), (mode, rep["log"])
    assert report["passed"]
