"""Description of the machine a benchmark ran on (goes into every JSON report)."""
from __future__ import annotations

import os
import platform
import sys


def describe_machine() -> dict:
    """Return CPU, core count, memory, OS, Python and key library versions."""
    info: dict = {
        "python": sys.version.split()[0],
        "implementation": platform.python_implementation(),
        "machine": platform.machine(),
        "system": f"{platform.system()} {platform.release()}",
        "cpu_count": os.cpu_count(),
    }
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
        with open("/proc/meminfo", encoding="utf-8") as fh:
            info["mem_total_kib"] = int(fh.readline().split()[1])
    except OSError:
        pass
    for mod in ("numpy", "scipy", "numba", "cflib"):
        try:
            info[f"{mod}_version"] = __import__(mod).__version__
        except Exception:  # noqa: BLE001 - a missing library is reported, not fatal
            info[f"{mod}_version"] = None
    info["openblas_coretype"] = os.environ.get("OPENBLAS_CORETYPE")
    return info
