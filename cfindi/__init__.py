"""cfindi: INDI control, simulation, identification and a radio link for the Crazyflie 2.1.

Copyright (C) 2026 cfindi developers. Licensed GPL-3.0-or-later (see LICENSE).

The mock Crazyflie and the GUI are the subpackages ``cfindi.mock`` and ``cfindi.ui``; their sources
are the checkout's top-level ``mock/`` and ``ui/`` folders (setup.py maps them when installing).
Run from a checkout (``PYTHONPATH=.``), :class:`_CheckoutFinder` does the same mapping.

Why the finder stays (docs/ARCHITECTURE.md, "Packaging"): a wheel holds ``cfindi/mock/`` (no
finder needed, none installed); a plain ``PYTHONPATH=.`` run has no installer-made mapping at all;
and setuptools' editable install maps ``cfindi.mock`` to the one tree it was installed from,
through a meta-path finder that a second checkout on ``PYTHONPATH`` (a git worktree sharing the
venv) does not override: without this finder first in ``sys.meta_path`` such a run would import
its own ``cfindi`` with the other tree's ``cfindi.mock``.
"""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

__version__ = "0.1.0"

#: subpackage -> its folder in a checkout, relative to the checkout root
CHECKOUT_FOLDERS = {"cfindi.mock": "mock", "cfindi.ui": "ui"}


class _CheckoutFinder:
    """Meta-path finder: ``cfindi.mock``/``cfindi.ui`` from the ``mock/``/``ui/`` folders of the
    checkout this ``cfindi`` was imported from (first in ``sys.meta_path``, so an editable
    install of another tree cannot mix trees; answers for those two names only)."""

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
        sys.meta_path.insert(0, _CheckoutFinder(root))


_install_checkout_finder()
