"""`cfindi mock`: run N simulated Crazyflies on udp://HOST:PORT..PORT+N-1 until interrupted
(the options and the run loop are the mock's own: mock/cli.py)."""
from __future__ import annotations

import argparse

from cfindi.mock import add_mock_arguments, run_mock


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `mock` sub-command."""
    p = sub.add_parser("mock", help="run simulated Crazyflies on UDP (cflib udp:// URIs)")
    add_mock_arguments(p)
    p.set_defaults(func=run_mock)
