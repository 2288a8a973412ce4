"""Fork server for the mutation check (docs/lockstep.md, "Mutation check"; not in CI).

cosmic-ray runs the test command once per mutant; on this shared VM most of a run is interpreter
start-up and imports (numpy, scipy, numba, pytest, cflib). The server imports those once (never
cfindi), and for every request forks a child that imports cfindi fresh from the source tree, i.e.
with the mutant cosmic-ray has just written, and runs pytest in-process:

    python tools/mutation_forkserver.py serve SOCK ROOT &             # ROOT = the tree copy
    python -S -I tools/mutation_forkserver.py run SOCK PYTEST-ARGS... # cosmic-ray's test-command

``run`` exits 0 when pytest passed, 1 otherwise (a failure, collection error or the 50 s
per-mutant limit); it waits for the server to come up rather than report a kill. NUMBA_DISABLE_JIT=1
(kernels run as Python: no per-mutant recompiles) and no bytecode files are forced in the children.
"""
from __future__ import annotations

import json
import os
import signal
import socket
import sys
import threading
import time

CHILD_LIMIT_S = 50.0


def _serve(sock_path: str, root: str) -> None:
    os.environ.setdefault("PYTEST_DISABLE_PLUGIN_AUTOLOAD", "1")
    os.environ.update(NUMBA_DISABLE_JIT="1", PYTHONDONTWRITEBYTECODE="1", QT_QPA_PLATFORM="offscreen")
    sys.dont_write_bytecode = True
    import cflib.crtp  # noqa: F401
    import cflib.utils.encoding  # noqa: F401
    import numba  # noqa: F401
    import numpy  # noqa: F401
    import pytest
    import scipy.linalg  # noqa: F401
    import scipy.signal  # noqa: F401
    import scipy.spatial.transform  # noqa: F401
    assert not any(m == "cfindi" or m.startswith("cfindi.") for m in sys.modules)
    if os.path.exists(sock_path):
        os.unlink(sock_path)
    srv = socket.socket(socket.AF_UNIX)
    srv.bind(sock_path)
    srv.listen(8)

    def handle(conn: socket.socket) -> None:
        data = b""
        while not data.endswith(b"\n"):
            chunk = conn.recv(65536)
            if not chunk:
                break
            data += chunk
        args = json.loads(data)["args"]
        pid = os.fork()
        if pid == 0:  # child: fresh cfindi imports from ROOT, output discarded
            srv.close()
            os.chdir(root)
            sys.path.insert(0, root)
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, 1)
            os.dup2(null, 2)
            try:
                rc = int(pytest.main(args))
            except BaseException:  # noqa: BLE001 - any crash of the mutant counts as a failure
                rc = 99
            os._exit(rc)
        deadline, rc = time.monotonic() + CHILD_LIMIT_S, None
        while time.monotonic() < deadline:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                rc = os.waitstatus_to_exitcode(status)
                break
            time.sleep(0.01)
        if rc is None:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            rc = 124
        conn.sendall(f"{rc}\n".encode())
        conn.close()

    while True:
        conn, _ = srv.accept()
        threading.Thread(target=handle, args=(conn,), daemon=True).start()


def _run(sock_path: str, args: list[str]) -> int:
    t0 = time.monotonic()
    while not os.path.exists(sock_path):  # server still starting: wait, never report a kill for it
        if time.monotonic() - t0 > 300:
            return 97
        time.sleep(0.2)
    s = socket.socket(socket.AF_UNIX)
    s.connect(sock_path)
    s.sendall((json.dumps({"args": args}) + "\n").encode())
    buf = b""
    while not buf.endswith(b"\n"):
        chunk = s.recv(64)
        if not chunk:
            break
        buf += chunk
    return 0 if int(buf or b"98") == 0 else 1


if __name__ == "__main__":
    if len(sys.argv) >= 4 and sys.argv[1] == "serve":
        _serve(sys.argv[2], sys.argv[3])
    elif len(sys.argv) >= 3 and sys.argv[1] == "run":
        sys.exit(_run(sys.argv[2], sys.argv[3:]))
    else:
        sys.exit(f"usage: {sys.argv[0]} serve SOCK ROOT | run SOCK PYTEST-ARGS...")
