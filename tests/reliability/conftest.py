"""Reliability campaign fixtures: cflib drivers, an artifact directory for measured numbers."""
from __future__ import annotations

import json
import logging
from pathlib import Path

import pytest

import cflib.crtp

cflib.crtp.init_drivers()
logging.getLogger("cflib").setLevel(logging.ERROR)

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts" / "reliability"


def save_numbers(name: str, data: object) -> Path:
    """Write the numbers a test measured to test-artifacts/reliability/<name>.json."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / f"{name}.json"
    path.write_text(json.dumps(data, indent=2, default=str) + "\n")
    return path


@pytest.fixture
def numbers():
    return save_numbers
