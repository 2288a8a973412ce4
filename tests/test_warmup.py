"""The warm-up touches every kernel family and reports the time each took; afterwards the work
of a flight (the mock's physics and INDI, the offboard outer loop) compiles nothing more; every
flying command has its kernel list, and says so on a cold cache."""
from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cfindi.errors import ConfigError
from cfindi.warmup import FOR_COMMAND, ensure_kernels, warm_up

ROOT = Path(__file__).resolve().parents[1]


def _compiled() -> dict[str, int]:
    """Compiled signatures of every numba dispatcher at module level of cfindi / mock."""
    from numba.core.dispatcher import Dispatcher

    out = {}
    for name, mod in list(sys.modules.items()):
        if mod is None or not name.startswith(("cfindi", "mock")):
            continue
        for attr, obj in list(vars(mod).items()):
            if isinstance(obj, Dispatcher):
                out[f"{name}.{attr}"] = len(obj.signatures)
    return out


def test_warm_up_runs_every_kernel_family_and_a_flight_compiles_nothing_more():
    spent = warm_up()
    assert set(spent) == {"sim_thesis", "sim_firmware", "sim_batch", "sim_fused", "mock", "offboard"}
    assert all(v > 0.0 and math.isfinite(v) for v in spent.values()), spent
    before = _compiled()
    assert sum(before.values()) > 10  # the kernels were found (and compiled or loaded)
    from cfindi.control.base import pack_reference
    from cfindi.offboard.control_loop import build_outer_loop
    from cfindi.mock import MockCrazyflie

    for controller in (1, 3):
        with MockCrazyflie(port=0, speed="stepped", controller=controller) as m:
            m.advance(0.1)
    setup = build_outer_loop("firmware_like")
    out = np.zeros(8)
    setup.outer.step_inplace(setup.outer.init(), np.zeros(12), pack_reference(batch_shape=()), out)
    assert np.all(np.isfinite(out))
    after = _compiled()
    new = {k: (before.get(k, 0), n) for k, n in after.items() if n != before.get(k, 0)}
    assert not new, f"compiled after the warm-up (inside a flight): {new}"


def test_every_flying_or_serving_command_has_a_kernel_list():
    assert {"demo", "fly", "mock", "gui", "bench", "tune"} <= set(FOR_COMMAND)
    with pytest.raises(ConfigError):
        ensure_kernels("nonsense")


def _run(args: list[str], cache: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env,
                          timeout=600, cwd=ROOT)


def test_fly_compiles_before_the_link_opens_and_says_so_only_when_cold(tmp_path):
    """Cold numba cache (an empty NUMBA_CACHE_DIR): ``cfindi fly`` prints the cold-cache line
    before it tries the link; the second run loads the cache and prints nothing about it."""
    args = ["-m", "cfindi.cli.main", "fly", "missions/hover.toml", "--mode", "offboard",
            "--uri", "udp://127.0.0.1:9", "--out", str(tmp_path / "out")]
    cold = _run(args, tmp_path / "nb")
    assert "cold numba cache: compiled" in cold.stderr, cold.stderr[-2000:]
    assert "before fly starts" in cold.stderr
    warm = _run(args, tmp_path / "nb")
    assert "cold numba cache" not in warm.stderr, warm.stderr[-2000:]
    assert cold.returncode == warm.returncode != 0  # nothing listens on port 9: refused
