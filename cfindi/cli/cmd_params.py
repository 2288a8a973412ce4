"""`cfindi params upload|show|diff --uri URI`: the onboard INDI parameter set on a vehicle.

    cfindi params upload indi.toml --uri udp://127.0.0.1:19850 [--persist] [--check]
    cfindi params show --uri URI [--group ctrlINDI] [--json]
    cfindi params diff indi.toml --uri URI          # exit 1 when the vehicle differs

Any identification output (``cfindi estimate ... --out params.toml``) is a valid FILE.
Exit codes: 0 ok, 1 differences (diff), 2 invalid/unsafe set, link or parameter error.
"""
from __future__ import annotations

import argparse
import json
import logging
import sys

from cfindi.fw import link_names as N


def _vehicle(args: argparse.Namespace):
    from cfindi.link import Vehicle

    logging.getLogger("cflib").setLevel(logging.CRITICAL)  # our errors say it once
    return Vehicle(args.uri).connect(args.timeout)


def _upload(args: argparse.Namespace) -> int:
    from cfindi.params.indi_set import load_param_set, validate
    from cfindi.params.upload import upload

    pset = load_param_set(args.file)
    validate(pset)  # offline check first: a bad file is refused before connecting
    note = _thrust_map_note(args.file, 3.7)
    if args.check:
        print(f"{args.file}: {len(pset)} parameters valid (not uploaded)")
        if note:
            print(note)
        return 0
    v = _vehicle(args)
    try:
        rep = upload(v, pset, persist=args.persist, progress=lambda s: print("  " + s))
    finally:
        v.close()
    print(f"uploaded {len(rep.written)} parameters to {args.uri}, every value read back"
          + ("; controller re-initialised" if rep.reinitialised else ""))
    if args.persist:
        print(f"persisted: {len(rep.persisted)}; volatile (re-upload after reboot): "
              f"{len(rep.not_persistent)}")
    if note:
        print(note)
    return 0


def _thrust_map_note(path: str | None, vbat: float) -> str | None:
    """One line on the file's ``[thrust_map]`` (offboard thrust mapping; not a firmware
    parameter, never uploaded), or None if it has none."""
    if not path:
        return None
    from cfindi.offboard.thrust import load_thrust_map
    from cfindi.errors import ConfigError
    from cfindi.offboard.thrust_pwm import PwmThrustMap

    try:
        m = load_thrust_map(path, 1.0, vbat)
    except ConfigError:  # no K_cmd and no table: nothing to report
        return None
    if not isinstance(m, PwmThrustMap):
        return None
    coef = ", ".join(f"{c:.5g}" for c in m.coef)
    return (f"thrust map (offboard thrust mapping, not a firmware parameter, not uploaded): "
            f"{m.model} [{coef}] N; full PWM gives {m.thrust(65535.0):.3f} N at {vbat:g} V")


def _show(args: argparse.Namespace) -> int:
    from cfindi.params.upload import show

    note = _thrust_map_note(args.thrust_map, args.vbat)

    v = _vehicle(args)
    try:
        values = show(v, tuple(args.group) if args.group else N.INDI_GROUPS)
    finally:
        v.close()
    if args.json:
        sys.stdout.write(json.dumps(values if note is None else {**values, "_thrust_map": note},
                                    indent=2) + "\n")
    else:
        for k, val in values.items():
            print(f"{k:32s} {val!r}")
        if note:
            print(note)
    return 0


def _diff(args: argparse.Namespace) -> int:
    from cfindi.params.indi_set import load_param_set
    from cfindi.params.upload import diff

    pset = load_param_set(args.file)
    v = _vehicle(args)
    try:
        rows = diff(v, pset)
    finally:
        v.close()
    n = 0
    for name, cur, new, differs in rows:
        if differs:
            n += 1
            print(f"{name:32s} vehicle {cur!r:>14}  file {new!r}")
    print(f"{n} of {len(rows)} parameters differ")
    note = _thrust_map_note(args.file, args.vbat)
    if note:
        print(note)
    return 1 if n else 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add `params` with its upload/show/diff sub-commands."""
    p = sub.add_parser("params", help="upload / show / diff the onboard INDI parameters")
    ps = p.add_subparsers(dest="params_command", metavar="ACTION", required=True)

    def common(q: argparse.ArgumentParser) -> None:
        q.add_argument("--uri", required=True, help="udp://127.0.0.1:19850 (mock) or radio://...")
        q.add_argument("--timeout", type=float, default=10.0, help="connect timeout [s]")

    u = ps.add_parser("upload", help="validate, upload in order (controller = 3 last), read back")
    u.add_argument("file", help="INDI parameter TOML (ctrlINDI.*, posCtrlIndi.*)")
    u.add_argument("--persist", action="store_true", help="store persistent params in EEPROM")
    u.add_argument("--check", action="store_true", help="only validate the file offline")
    common(u)
    u.set_defaults(func=_upload)
    s = ps.add_parser("show", help="read the INDI parameters from the vehicle")
    s.add_argument("--group", action="append", help="parameter group (repeatable)")
    s.add_argument("--json", action="store_true")
    s.add_argument("--thrust-map", help="also report this file's [thrust_map] (offboard only)")
    s.add_argument("--vbat", type=float, default=3.7, help="battery voltage for the thrust "
                   "map report [V] (3.7)")
    common(s)
    s.set_defaults(func=_show)
    d = ps.add_parser("diff", help="compare a parameter file with the vehicle")
    d.add_argument("file")
    d.add_argument("--vbat", type=float, default=3.7, help="battery voltage for the thrust "
                   "map report [V] (3.7)")
    common(d)
    d.set_defaults(func=_diff)
