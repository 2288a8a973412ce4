"""The mock as a child process (used by the demo and the GUI): own interpreter, real cflib."""
from __future__ import annotations

import threading

from cfindi.mock.process import MockProcess
from tests.mock.conftest import close, connect, wait_until


def test_child_mock_serves_cflib_and_reports_its_statistics():
    with MockProcess(controller=3, seed=2, timeout=60.0) as proc:
        assert proc.running and proc.proc.pid
        assert not any(t.name.startswith("mock-") for t in threading.enumerate())  # not here
        cf = connect(proc.uri, timeout=30.0)
        try:
            assert cf.param.get_value("stabilizer.controller") == "3"
        finally:
            close(cf)
    assert not proc.running
    assert wait_until(lambda: any("handler error" in ln for ln in proc.stderr_tail))
    assert any(" 0 handler error(s)" in ln for ln in proc.stderr_tail)
