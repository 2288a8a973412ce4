"""`cfindi gui`: start the desktop ground station (the same as the `cfindi-gui` script)."""
from __future__ import annotations

import argparse


def _cmd(args: argparse.Namespace) -> int:
    from cfindi.ui.app import run

    return run(args)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `gui` sub-command."""
    from cfindi.ui.app import add_arguments

    p = sub.add_parser("gui", help="start the desktop ground station (PySide6 + pyqtgraph)")
    add_arguments(p)
    p.set_defaults(func=_cmd)
