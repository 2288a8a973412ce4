"""cfindi: INDI control, simulation, identification and a radio link for the Crazyflie 2.1.

Copyright (C) 2026 cfindi developers. Licensed GPL-3.0-or-later (see LICENSE).
"""
from __future__ import annotations

__version__ = "0.1.0"
