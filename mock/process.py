"""The mock as a child process (``python -m cfindi.mock --port 0``), owned by the GUI or the demo.

A child process keeps the simulated vehicle's 1 kHz Python loop off the ground station's
interpreter (a real vehicle never shares its GIL), and a mock crash cannot take the ground
station down. Same options as the mock CLI; the URI is the first line the mock prints (after
it has loaded its numba kernels: warm the cache first, :func:`cfindi.warmup.ensure_kernels`).
"""
from __future__ import annotations

import collections
import subprocess
import sys
import threading
from collections.abc import Mapping

from cfindi.errors import LinkError, LinkTimeout


class MockProcess:
    """Start ``python -m cfindi.mock`` on an ephemeral port; :attr:`uri` once it listens."""

    def __init__(self, *, controller: int = 3, seed: int = 0,
                 faults: Mapping[str, float] | None = None, timeout: float = 10.0,
                 extra_args: tuple[str, ...] = ()) -> None:
        args = [sys.executable, "-m", "cfindi.mock", "--port", "0", "--controller", str(int(controller)),
                "--seed", str(int(seed)), *extra_args]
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
        #: the child's last stderr lines (its exit statistics, a traceback)
        self.stderr_tail: collections.deque[str] = collections.deque(maxlen=50)
        # keep draining both pipes so a full pipe never blocks the child
        threading.Thread(target=self._drain, args=(self.proc.stdout, None), daemon=True).start()
        threading.Thread(target=self._drain, args=(self.proc.stderr, self.stderr_tail),
                         daemon=True).start()

    @staticmethod
    def _drain(stream, keep) -> None:
        if stream is not None:
            for line in stream:
                if keep is not None:
                    keep.append(line.rstrip("\n"))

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

    def __enter__(self) -> MockProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
