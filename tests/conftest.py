"""Shared pytest configuration: offscreen Qt, seeded randomness."""
from __future__ import annotations

import os

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
