"""The warm-up: every kernel family, and the cold-cache line of the flying commands."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from cfindi.errors import ConfigError
from cfindi.warmup import FOR_COMMAND, ensure_kernels, warm_up

ROOT = Path(__file__).resolve().parents[1]


def test_warm_up_runs_every_kernel_family():
    spent = warm_up()
    assert set(spent) == {"sim_thesis", "sim_firmware", "sim_batch", "sim_fused", "mock", "offboard"}
    assert all(v >= 0.0 for v in spent.values())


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
