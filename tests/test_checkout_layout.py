"""A checkout maps cfindi.mock/cfindi.ui to its top-level mock/ and ui/ folders."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import cfindi

ROOT = Path(cfindi.__file__).resolve().parents[1]


def test_subpackages_resolve_to_the_checkout_folders() -> None:
    """(A source-tree test: `dev.py installed` does not run it against the wheel.)"""
    for name, folder in cfindi.CHECKOUT_FOLDERS.items():
        spec = importlib.util.find_spec(name)
        assert spec is not None and Path(spec.origin) == ROOT / folder / "__init__.py"
    assert importlib.util.find_spec("cfindi.mock.server").origin == str(ROOT / "mock" / "server.py")
    assert importlib.util.find_spec("cfindi.nothing_there") is None
