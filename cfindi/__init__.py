"""cfindi: INDI control, simulation, identification and a radio link for the Crazyflie 2.1.

Copyright (C) 2026 cfindi developers. Licensed GPL-3.0-or-later (see LICENSE).

The mock Crazyflie and the GUI are the subpackages ``cfindi.mock`` and ``cfindi.ui``; their sources
are the checkout's top-level ``mock/`` and ``ui/`` folders (setup.py maps them when installing).
Run from a checkout (``PYTHONPATH=.``), :class:`_CheckoutFinder` does the same mapping.
"""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

__version__ = "0.1.0"

#: subpackage -> its folder in a checkout, relative to the checkout root
CHECKOUT_FOLDERS = {"cfindi.mock": "mock", "cfindi.ui": "ui"}


class _CheckoutFinder:
    """Meta-path finder: ``cfindi.mock``/``cfindi.ui`` from a checkout's ``mock/``/``ui/``
    (consulted after the normal finders, so an installed ``cfindi/mock/`` always wins)."""

    def __init__(self, root: Path) -> None:
        self.root = root

    def find_spec(self, name: str, path: object = None, target: object = None):
        folder = CHECKOUT_FOLDERS.get(name)
        if folder is None:
            return None
        init = self.root / folder / "__init__.py"
        if not init.is_file():
            return None
        return importlib.util.spec_from_file_location(
            name, init, submodule_search_locations=[str(init.parent)])


def _install_checkout_finder() -> None:
    here = Path(__file__).resolve().parent
    root = here.parent
    if (here / "mock").is_dir() or not (root / "pyproject.toml").is_file():
        return  # an installed package (or no checkout around it)
    if not any(isinstance(f, _CheckoutFinder) for f in sys.meta_path):
        sys.meta_path.append(_CheckoutFinder(root))


_install_checkout_finder()
