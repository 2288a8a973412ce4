"""Firmware facts and firmware-form controllers: names, INDI, legacy mixer, PID baseline."""
from __future__ import annotations
