"""Entry point of the `cfindi` console script.

Every sub-command is a module in :data:`COMMAND_MODULES` exposing
``register(subparsers) -> None``; the registered parser sets ``func`` (``args -> int``).
Modules are imported lazily so a broken optional part never hides the others.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from cfindi import __version__
from cfindi.errors import CfindiError

#: Sub-command modules, in the order they appear in ``cfindi --help``.
COMMAND_MODULES: tuple[str, ...] = (
    "cfindi.cli.cmd_sim",
    "cfindi.cli.cmd_bench",
    "cfindi.cli.cmd_mock",
    "cfindi.cli.cmd_estimate",
    "cfindi.cli.cmd_log",
    "cfindi.cli.cmd_analyze",
    "cfindi.cli.cmd_params",
    "cfindi.cli.cmd_fly",
    "cfindi.cli.cmd_swarm",
    "cfindi.cli.cmd_demo",
    "cfindi.cli.cmd_tune",
    "cfindi.cli.cmd_gui",
)


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every available sub-command."""
    parser = argparse.ArgumentParser(prog="cfindi", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"cfindi {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # not written yet
                continue
            raise
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the process exit code (0 ok, 1 failed criterion, 2 usage/input error)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except CfindiError as exc:
        print(f"cfindi {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into e.g. `head`: not an error of the command
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no flush error at exit
        return 0
    except KeyboardInterrupt:
        print(f"cfindi {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
