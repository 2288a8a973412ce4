"""Thesis-form INDI control: filters H(z)/A(z), inner and outer loops (batched, numba)."""
from __future__ import annotations
