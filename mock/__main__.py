"""`python -m cfindi.mock` (also the `cfindi-mock` script): same options as `cfindi mock`."""
from __future__ import annotations

import argparse
import sys

from cfindi.errors import CfindiError


def main(argv: list[str] | None = None) -> int:
    from cfindi.mock.cli import add_mock_arguments, run_mock

    p = argparse.ArgumentParser(prog="python -m cfindi.mock", description=__doc__)
    add_mock_arguments(p)
    args = p.parse_args(argv)
    try:
        return run_mock(args)
    except CfindiError as exc:
        print(f"mock: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
