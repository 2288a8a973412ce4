"""Closed-loop transfer functions of the INDI loops and disturbance-rejection analysis."""
from __future__ import annotations
