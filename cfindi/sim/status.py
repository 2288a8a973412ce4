"""ExitStatus: the per-vehicle outcome of a simulation run (a leaf module: result.py and
metrics.py both use it)."""
from __future__ import annotations

import enum


class ExitStatus(enum.IntEnum):
    """Per-vehicle outcome of a run (worst wins for a batch)."""

    COMPLETE = 0   #: ran to the end
    DIVERGED = 1   #: position error or body rate beyond the divergence limits
    CRASHED = 2    #: hit the floor too fast or too tilted
    NAN = 3        #: state became non-finite
