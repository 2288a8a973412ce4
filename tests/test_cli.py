"""The CLI entry point parses, lists commands and reports errors with exit code 2."""
from __future__ import annotations

import pytest

from cfindi.cli.main import build_parser, main


def test_help_lists_bench():
    text = build_parser().format_help()
    assert "bench" in text


def test_no_command_returns_usage_code(capsys):
    assert main([]) == 2


def test_unknown_command_exits_2():
    with pytest.raises(SystemExit) as exc:
        main(["no-such-command"])
    assert exc.value.code == 2
