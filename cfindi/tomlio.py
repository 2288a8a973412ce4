"""TOML in and out, in one place: the tomllib/tomli shim, reading with ConfigError, writing.

Reading uses :mod:`tomllib` (Python >= 3.11) or its backport ``tomli``; writing uses ``tomli-w``
(the full TOML string escaping and table layout). Every failure is a
:class:`~cfindi.errors.ConfigError` naming the file.
"""
from __future__ import annotations

import os
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w

from cfindi.errors import ConfigError

try:
    import tomllib
except ImportError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

TOMLDecodeError = tomllib.TOMLDecodeError


def loads(text: str, source: str) -> dict[str, Any]:
    """Parse TOML ``text``; ``source`` names it in the ConfigError."""
    try:
        return tomllib.loads(text)
    except TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML: {exc}") from exc


def load_file(path: str | Path, what: str = "TOML file") -> dict[str, Any]:
    """Read and parse the TOML file ``path``; ``what`` says what it is in the error."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise ConfigError(f"{what} not found: {p}") from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p}: not a text file (byte {exc.start} is not UTF-8): a {what} is "
                          "a TOML text file") from exc
    except IsADirectoryError as exc:
        raise ConfigError(f"{p}: is a directory, not a {what}") from exc
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the {what}: {exc.strerror or exc}") from exc
    return loads(text, f"{what} {p}")


def load_resource(package: str, name: str, what: str = "TOML file") -> dict[str, Any]:
    """Read and parse the packaged data file ``name`` of ``package`` (e.g. ``data/gains.toml``)."""
    try:
        text = resources.files(package).joinpath(name).read_text("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read packaged {what} {package}/{name}: {exc}") from exc
    return loads(text, f"{what} {Path(name).name}")


def dumps(data: dict[str, Any]) -> str:
    """TOML text of ``data`` (nested dicts become tables)."""
    return tomli_w.dumps(data)


def write_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file and an atomic replace."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path
