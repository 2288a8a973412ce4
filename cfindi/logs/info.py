"""What a log holds and which estimators it can feed (``cfindi log info``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from cfindi.logs import read_log
from cfindi.logs.flightlog import FlightLog
from cfindi.logs.segments import find_gaps


def channel_faults(log: FlightLog) -> dict[str, str]:
    """Channels that look faulty: stuck at one value over the whole log, or an RPM channel far
    from the others (see also cfindi.ident.rpm)."""
    from cfindi.fw import ident_names as FN

    out = {}
    for n in (FN.VBAT, FN.VBAT_MV) + FN.RPM + FN.GYRO + FN.ACC_BODY:
        if n in log:
            _, v = log.series(n)
            if v.size > 100 and np.ptp(v) == 0.0:
                out[n] = f"stuck at {v[0]:g} for the whole log ({v.size} samples)"
    rpm = [n for n in FN.RPM if n in log and n not in out]
    if len(rpm) >= 3:
        med = {n: float(np.nanmedian(log.series(n)[1])) for n in rpm}
        for n, m in med.items():
            ref = np.median([v for k, v in med.items() if k != n])
            if ref > 0 and not (0.6 <= m / ref <= 1.6):
                out[n] = f"median {m:.0f} rpm is {m / ref:.2f} x the other channels'"
    return out


def usable_estimators(log: FlightLog) -> dict[str, tuple[bool, str]]:
    """estimator -> (can run, why / what it would use)."""
    from cfindi.fw import ident_names as FN
    from cfindi.ident.motors import pwm_columns, vbat_series
    from cfindi.ident.rpm import has_rpm
    from cfindi.ident.signals import CMD_RPY, CMD_THRUST, GYRO

    def grp(groups):
        return next((g for g in groups if all(n in log for n in g)), None)

    rates = grp(GYRO)
    cmd = grp(CMD_RPY[:2])
    pwm = pwm_columns(log)
    vb = vbat_series(log)
    thr = log.first_present(*CMD_THRUST[:3])
    if cmd:
        src = "logged commands " + ", ".join(cmd)
    elif pwm:
        src = "commands from " + ", ".join(pwm) + (f" + {vb[0]}" if vb else
                                                   " (no battery column: not compensated)")
    else:
        src = None
    out = {}
    out["effectiveness"] = ((True, f"{', '.join(rates)}; {src}") if rates and src else
                            (False, "needs body rates (gyro.*) and commands or motor PWM"))
    acc = FN.ACC_BODY[2] in log or FN.STATE_AZ in log
    tsrc = thr or (src and "thrust from motor PWM")
    out["thrust-map"] = ((True, f"{tsrc}; specific force") if acc and tsrc else
                         (False, "needs acc.z (or stateEstimate.az) and a thrust command or PWM"))
    if has_rpm(log) and pwm:
        out["actuator"] = (True, "PWM -> RPM response (RPM deck; no thrust steps needed)")
    elif tsrc and FN.ACC_BODY[2] in log:
        out["actuator"] = (True, "thrust steps in the command seen in acc.z (needs clean "
                                 "steps; see cfindi.ident.manoeuvres)")
    else:
        out["actuator"] = (False, "needs rpm.m1..m4 + PWM, or a thrust command and acc.z")
    return out


def log_info(path: str | Path, *, event: str | None = None) -> dict:
    """JSON-ready description of one log file."""
    log = read_log(path, event=event)
    from cfindi.fw import ident_names as FN
    from cfindi.ident.motors import vbat_series

    names = log.names
    gaps = find_gaps(log, names)
    d = {"path": str(path), "format": {"cfindi": "cfindi CSV + sidecar", "cfclient":
                                       "cfclient log-to-file CSV", "usdlog":
                                       "micro-SD deck binary"}.get(log.kind, log.kind),
         "truncated": bool(log.truncated), "variables": names, "rows": len(log),
         "duration_s": log.duration, "rate_hz": log.rate_hz,
         "gaps": {"n_gaps": len(gaps), "missing_periods": int(sum(g.missing for g in gaps)),
                  "gap_time_s": float(sum(g.duration for g in gaps)),
                  "longest_gap_s": max((g.duration for g in gaps), default=0.0),
                  "gaps": [g.to_dict() for g in gaps[:20]]},
         "channel_faults": channel_faults(log),
         "estimators": usable_estimators(log)}
    if log.kind == "usdlog":
        d["events"] = log.meta.extra.get("usd_events", {})
        d["event_info"] = log.meta.extra.get("usd_event_info", {})
        d["event"] = log.meta.extra.get("event")
        d["types"] = log.meta.extra.get("types", {})
    vb = vbat_series(log)
    if vb is not None and vb[2].size:
        v = vb[2]
        d["battery_v"] = [float(v[:50].mean()), float(v[-50:].mean()), float(v.min())]
    d["firmware_event_default"] = FN.USD_FIXED_EVENT
    return d
