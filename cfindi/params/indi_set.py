"""INDI parameter sets (TOML) for the onboard firmware controller: load and validate.

Accepted layouts (firmware parameter names, exactly as the firmware spells them):

* the identification output (``cfindi estimate``): its ``[params]`` table is used, ``[meta]``,
  ``[ci95]`` and ``[not_uploadable]`` are ignored;
* a flat table: ``"ctrlINDI.g1_p" = 0.0066``;
* group tables: ``[ctrlINDI]`` / ``g1_p = 0.0066``;
* any value may be ``{ value = 0.0066, source = "..." }``.

Validation (before anything is sent): every name belongs to ``ctrlINDI`` / ``posCtrlIndi`` or is
``stabilizer.controller`` (which must be 3), exists in the vehicle's TOC, is writable, the value is
finite and representable in the TOC type, and inside the plausibility range of :data:`SAFE_RANGES`
(values outside are refused as unsafe: e.g. a negative G1 inverts the control, a filter cut-off
above Nyquist, ``outerLoopActive = 0`` with its degrees-as-radians bug).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cfindi import tomlio
from cfindi.errors import ConfigError, ParamError
from cfindi.fw import link_names as N
from cfindi.fw import names as fwnames
from cfindi.fw.safe_ranges import INIT_ONLY, SAFE_RANGES
from cfindi.link.params import ParamInfo, coerce


@dataclass(frozen=True)
class ParamSet:
    """Ordered firmware name -> value, with the file it came from."""

    values: dict[str, float | int]
    source: str

    def __len__(self) -> int:
        return len(self.values)


def _num(v: Any, where: str) -> float | int:
    if isinstance(v, Mapping):
        if "value" not in v:
            raise ConfigError(f"{where}: table without 'value'")
        v = v["value"]
    if isinstance(v, bool):
        return int(v)
    if not isinstance(v, (int, float)):
        raise ConfigError(f"{where}: value {v!r} is not a number")
    if not math.isfinite(float(v)):
        raise ConfigError(f"{where}: value {v!r} is not finite")
    return v


def param_set_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> ParamSet:
    """Flatten any accepted layout to ``{firmware name: value}`` (ConfigError if malformed)."""
    if "params" in data and isinstance(data["params"], Mapping):
        data = data["params"]
    out: dict[str, float | int] = {}
    for key, val in data.items():
        if key in ("meta", "ci95", "not_uploadable"):
            continue
        if "." in key:
            out[key] = _num(val, f"{source}: {key}")
        elif isinstance(val, Mapping) and "value" not in val:
            for sub, v in val.items():
                out[f"{key}.{sub}"] = _num(v, f"{source}: {key}.{sub}")
        else:
            raise ConfigError(f"{source}: {key!r} is not a firmware parameter name (group.name)")
    if not out:
        raise ConfigError(f"{source}: no parameters")
    return ParamSet(out, source)


def load_param_set(path: str | Path) -> ParamSet:
    """Read an INDI parameter TOML (any accepted layout)."""
    p = Path(path)
    data = tomlio.load_file(p, "parameter file")
    return param_set_from_dict(data, str(p))


def _at_type(info: ParamInfo, bound: float) -> float | int:
    """A float range bound rounded as the vehicle stores floats (integers compare exactly)."""
    return coerce(info, bound) if info.is_float and math.isfinite(bound) else bound


def validate(pset: ParamSet, toc: Mapping[str, ParamInfo] | None = None) -> dict[str, float | int]:
    """Check every entry; returns the values as they will be stored (TOC-typed).

    Args:
        toc: the vehicle's parameter TOC; None checks only against the firmware catalogue
            (cfindi.fw.names), e.g. before connecting.

    Raises:
        ConfigError: listing every problem found (nothing is sent when this raises).
    """
    problems: list[str] = []
    out: dict[str, float | int] = {}
    groups = tuple(f"{g}." for g in N.INDI_GROUPS)
    for name, value in pset.values.items():
        if not (name.startswith(groups) or name == N.CONTROLLER):
            problems.append(f"{name}: not part of an INDI parameter set "
                            f"({', '.join(N.INDI_GROUPS)}, {N.CONTROLLER})")
            continue
        if toc is not None:
            info = toc.get(name)
            if info is None:
                problems.append(f"{name}: not in the vehicle's parameter TOC")
                continue
        else:
            fw = fwnames.PARAM_BY_NAME.get(name)
            if fw is None:
                problems.append(f"{name}: unknown firmware parameter")
                continue
            info = ParamInfo(name, fw.ctype, fw.readonly, fw.persistent)
        if info.readonly:
            problems.append(f"{name}: read-only")
            continue
        try:
            stored = coerce(info, value)
        except ParamError as exc:
            problems.append(str(exc))
            continue
        lo, hi = SAFE_RANGES.get(name, (-math.inf, math.inf))
        # compare at the TOC type's precision: 0.05 stored as float32 is 0.0500000007 > 0.05
        if not _at_type(info, lo) <= stored <= _at_type(info, hi):
            problems.append(f"{name} = {value!r}: unsafe, allowed [{lo:g}, {hi:g}]")
            continue
        out[name] = stored
    if problems:
        raise ConfigError(f"{pset.source}: parameter set refused, nothing sent:\n  "
                          + "\n  ".join(problems))
    return out


def upload_order(values: Mapping[str, float | int]) -> list[tuple[str, float | int]]:
    """Upload order: the INDI groups in file order, ``stabilizer.controller = 3`` LAST (so the
    controller init reads the new filter cut-offs)."""
    order = [(k, v) for k, v in values.items() if k != N.CONTROLLER]
    order.append((N.CONTROLLER, N.CONTROLLER_INDI))
    return order
