"""The table of bad-input cases (mission files, parameter files/values, logs, CLI arguments).

Each case: ``(name, kind, payload, expect)``; ``tests/reliability/test_bad_input.py`` runs every
one against a recording mock and docs/reliability.md lists them. ``expect`` is a substring of
the one error line.
"""
from __future__ import annotations

import math

MISSION_OK_HEAD = '[mission]\nname = "bad"\nmode = "offboard"\n'
ARM_TAKEOFF = '[[steps]]\ntype = "arm"\n[[steps]]\ntype = "takeoff"\nheight = 0.5\n'
LAND = '[[steps]]\ntype = "land"\n'

#: mission files given to ``cfindi fly FILE --uri <mock>``: exit 2, one error line, 0 packets
MISSIONS: list[tuple[str, str | bytes | None, str]] = [
    ("mission-missing-file", None, "not found"),
    ("mission-not-toml", "this is = = not toml [", "TOML"),
    ("mission-empty", "", "no [mission] table"),
    ("mission-binary-bytes", bytes(range(256)) * 4, "not a text file"),
    ("mission-no-mission-table", ARM_TAKEOFF + LAND, "no [mission] table"),
    ("mission-no-mode", '[mission]\nname = "b"\n' + ARM_TAKEOFF + LAND, "has no mode"),
    ("mission-table-is-a-value", 'mission = "fly"\n' + ARM_TAKEOFF + LAND, "must be the [mission] table"),
    ("mission-no-steps", MISSION_OK_HEAD, "no [[steps]]"),
    ("mission-unknown-top-key", MISSION_OK_HEAD + "[extra]\na = 1\n" + ARM_TAKEOFF + LAND, "unknown top-level"),
    ("mission-unknown-mission-key", MISSION_OK_HEAD + "speed = 3\n" + ARM_TAKEOFF + LAND, "unknown key"),
    ("mission-bad-mode", '[mission]\nname = "b"\nmode = "sideways"\n' + ARM_TAKEOFF + LAND, "mode must be"),
    ("mission-unknown-step-type", MISSION_OK_HEAD + '[[steps]]\ntype = "loop"\n', "loop"),
    ("mission-missing-field", MISSION_OK_HEAD + '[[steps]]\ntype = "takeoff"\n', "height"),
    ("mission-nan-height", MISSION_OK_HEAD + '[[steps]]\ntype = "takeoff"\nheight = nan\n', "finite"),
    ("mission-inf-duration", MISSION_OK_HEAD + ARM_TAKEOFF + '[[steps]]\ntype = "hover"\nduration = inf\n' + LAND, "finite"),
    ("mission-negative-duration", MISSION_OK_HEAD + ARM_TAKEOFF + '[[steps]]\ntype = "hover"\nduration = -1.0\n' + LAND, "duration"),
    ("mission-string-height", MISSION_OK_HEAD + '[[steps]]\ntype = "takeoff"\nheight = "high"\n', "height"),
    ("mission-unknown-step-key", MISSION_OK_HEAD + '[[steps]]\ntype = "takeoff"\nheight = 0.5\nspin = 1\n', "spin"),
    ("mission-outside-geofence", MISSION_OK_HEAD + ARM_TAKEOFF
     + '[[steps]]\ntype = "goto"\npos_ned = [9.0, 0.0, -0.5]\nduration = 2.0\n' + LAND, "fence"),
    ("mission-offboard-heading", MISSION_OK_HEAD + ARM_TAKEOFF
     + '[[steps]]\ntype = "goto"\npos_ned = [0.0, 0.0, -0.5]\nyaw = 1.57\nduration = 2.0\n' + LAND,
     "needs onboard mode"),
    ("mission-vec3-wrong-length", MISSION_OK_HEAD + ARM_TAKEOFF
     + '[[steps]]\ntype = "goto"\npos_ned = [0.0, 0.0]\nduration = 2.0\n' + LAND, "pos_ned"),
    ("mission-bad-criterion", MISSION_OK_HEAD + ARM_TAKEOFF
     + '[[steps]]\ntype = "hover"\nduration = 2.0\ncriteria = { fast = 1 }\n' + LAND, "fast"),
    ("mission-goto-before-takeoff", MISSION_OK_HEAD
     + '[[steps]]\ntype = "goto"\npos_ned = [0.0, 0.0, -0.5]\nduration = 2.0\n' + LAND, "takeoff"),
    ("mission-rate-out-of-range", '[mission]\nname = "b"\nmode = "onboard"\ntelemetry_rate_hz = 1000\n' + ARM_TAKEOFF + LAND, "telemetry_rate_hz"),
    ("mission-nan-safety", '[mission]\nname = "b"\nmode = "onboard"\n[mission.safety]\ntilt_max = nan\n' + ARM_TAKEOFF + LAND, "finite"),
    ("mission-params-file-missing", '[mission]\nname = "b"\nmode = "onboard"\nparams = "nope.toml"\n' + ARM_TAKEOFF + LAND, "not found"),
]

#: INDI parameter files given to ``cfindi params upload FILE --uri <mock>``
PARAM_FILES: list[tuple[str, str | None, str]] = [
    ("pfile-missing-file", None, "not found"),
    ("pfile-not-toml", "ctrlINDI.g1_p = = 1", "TOML"),
    ("pfile-empty", "", "no parameters"),
    ("pfile-nan", '"ctrlINDI.g1_p" = nan\n', "not finite"),
    ("pfile-inf", '"ctrlINDI.g1_q" = inf\n', "not finite"),
    ("pfile-negative-g1-unsafe", '"ctrlINDI.g1_p" = -0.005\n', "unsafe"),
    ("pfile-cutoff-above-nyquist", '"ctrlINDI.filt_cutoff" = 400.0\n', "unsafe"),
    ("pfile-outer-loop-off", '"ctrlINDI.outerLoopActive" = 0\n', "unsafe"),
    ("pfile-controller-not-indi", '"stabilizer.controller" = 1\n', "unsafe"),
    ("pfile-wrong-type", '"ctrlINDI.g1_p" = "big"\n', "not a number"),
    ("pfile-unknown-name", '"ctrlINDI.g9_z" = 0.1\n', "unknown"),
    ("pfile-not-indi-group", '"sim.windX" = 1.0\n', "not part of an INDI"),
    ("pfile-no-group", 'g1_p = 0.005\n', "not a firmware parameter name"),
    ("pfile-table-without-value", '[ctrlINDI]\ng1_p = { source = "x" }\n', "without 'value'"),
    ("pfile-one-bad-among-good", '"ctrlINDI.g1_p" = 0.006\n"ctrlINDI.g1_q" = nan\n', "not finite"),
]

#: values given to Vehicle.params.set(name, value) on a connected vehicle: ParamError
PARAM_VALUES: list[tuple[str, str, object, str]] = [
    ("pvalue-nan", "ctrlINDI.g1_p", math.nan, "not finite"),
    ("pvalue-inf", "ctrlINDI.g1_p", math.inf, "not finite"),
    ("pvalue-minus-inf", "posCtrlIndi.K_xi_x", -math.inf, "not finite"),
    ("pvalue-float-overflow", "ctrlINDI.g1_p", 1e39, "overflows"),
    ("pvalue-uint8-out-of-range", "stabilizer.controller", 300, "outside"),
    ("pvalue-uint8-negative", "stabilizer.controller", -1, "outside"),
    ("pvalue-uint8-fraction", "stabilizer.controller", 2.5, "not an integer"),
    ("pvalue-string", "ctrlINDI.g1_p", "0.005", "not a number"),
    ("pvalue-none", "ctrlINDI.g1_p", None, "not a number"),
    ("pvalue-list", "ctrlINDI.g1_p", [0.005], "not a number"),
    ("pvalue-unknown-name", "ctrlINDI.nope", 1.0, "not in the vehicle's TOC"),
    ("pvalue-no-group", "g1_p", 1.0, "not in the vehicle's TOC"),
    ("pvalue-read-only", "deck.bcFlow2", 0, "read-only"),
]

#: log files given to ``cfindi estimate effectiveness FILE --no-plots``: exit 2, one error line
LOGS: list[tuple[str, bytes | None, str]] = [
    ("log-missing-file", None, "no such file"),
    ("log-empty", b"", "empty"),
    ("log-binary-garbage", bytes(range(256)) * 4, ""),
    ("log-header-only", b"time,gyro.x,gyro.y,gyro.z\n", ""),
    ("log-non-numeric", b"time,gyro.x\n0.0,1.0\n0.01,abc\n0.02,1.0\n", ""),
    ("log-time-not-increasing", b"time,gyro.x\n0.0,1.0\n0.02,1.0\n0.01,1.0\n", ""),
    ("log-duplicate-columns", b"time,gyro.x,gyro.x\n0.0,1.0,1.0\n0.01,1.0,1.0\n", ""),
    ("log-usdlog-truncated", b"\xbc\x01\x00", ""),
    ("log-missing-columns", b"time,foo\n0.0,1.0\n0.01,1.0\n0.02,1.0\n", ""),
]

#: CLI argument vectors ({uri} = the recording mock): exit 2, exactly one error line
CLI_ARGS: list[tuple[str, list[str], str]] = [
    ("cli-fly-no-uri", ["fly", "missions/hover.toml"], "required: --uri"),
    ("cli-fly-bad-mode", ["fly", "missions/hover.toml", "--uri", "{uri}", "--mode", "sideways"], "invalid choice"),
    ("cli-fly-no-mission", ["fly", "--uri", "{uri}"], "required"),
    ("cli-fly-bad-uri-scheme", ["fly", "missions/hover.toml", "--uri", "tcp://127.0.0.1:1"], "unsupported link URI"),
    ("cli-params-bad-timeout", ["params", "show", "--uri", "{uri}", "--timeout", "soon"], "invalid float"),
    ("cli-params-unknown-action", ["params", "erase", "--uri", "{uri}"], "invalid choice"),
    ("cli-mock-loss-probability", ["mock", "--loss-in", "2", "--duration", "0.1", "--port", "0"], "probability"),
    ("cli-mock-port-out-of-range", ["mock", "--port", "70000", "--duration", "0.1"], "port"),
    ("cli-bench-unknown", ["bench", "warp"], "invalid choice"),
    ("cli-unknown-command", ["teleport"], "invalid choice"),
]
