"""The embedded mock as a child process (``python -m mock --port 0``), owned by the GUI.

A child process keeps the simulated vehicle's 1 kHz Python loop off the GUI's interpreter: no
GIL contention with the UI thread, and a mock crash cannot take the GUI down. Same options as the
mock CLI; the URI is the first line the mock prints.
"""
from __future__ import annotations

import subprocess
import sys
import threading
from collections.abc import Mapping

from cfindi.errors import LinkError, LinkTimeout


class MockProcess:
    """Start ``python -m mock`` on an ephemeral port; :attr:`uri` once it listens."""

    def __init__(self, *, controller: int = 3, seed: int = 0,
                 faults: Mapping[str, float] | None = None, timeout: float = 10.0) -> None:
        args = [sys.executable, "-m", "mock", "--port", "0", "--controller", str(int(controller)),
                "--seed", str(int(seed))]
        for k, v in (faults or {}).items():
            args += ["--" + k.replace("_", "-"), repr(float(v))]
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True)
        line: list[str] = []
        got = threading.Event()

        def read_first() -> None:
            line.append(self.proc.stdout.readline() if self.proc.stdout else "")
            got.set()

        threading.Thread(target=read_first, daemon=True).start()
        if not got.wait(timeout):
            self.stop()
            raise LinkTimeout(f"the mock process did not report its address within {timeout:.0f} s")
        self.uri = line[0].strip()
        if not self.uri.startswith("udp://"):
            err = self.proc.stderr.read() if self.proc.poll() is not None and self.proc.stderr else ""
            self.stop()
            raise LinkError(f"the mock process failed to start: {self.uri or err.strip()[-500:]}")
        # keep draining its output so a full pipe never blocks it
        threading.Thread(target=self._drain, daemon=True).start()

    def _drain(self) -> None:
        for stream in (self.proc.stdout,):
            if stream is not None:
                for _ in stream:
                    pass

    @property
    def running(self) -> bool:
        """True while the child process lives."""
        return self.proc.poll() is None

    def stop(self, timeout: float = 3.0) -> None:
        """Terminate the child (kill after ``timeout`` [s]). Idempotent."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout)
