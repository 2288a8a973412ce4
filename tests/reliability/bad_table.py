"""Print the bad-input table of docs/reliability.md with the message each case really gets.

    python -m tests.reliability.bad_table > /tmp/table.md

Runs every file / CLI case of :mod:`tests.reliability.bad_cases` through ``cfindi.cli.main``
offline (each is refused before a link is opened; the URI is a closed local port) and records
the exit code and the one stderr line. Parameter values need a connected vehicle: their rows
show the expected text (``test_bad_input.py`` checks it against the mock).
"""
from __future__ import annotations

import contextlib
import io
import sys
import tempfile
from pathlib import Path

from cfindi.cli.main import main
from tests.reliability import bad_cases as C

DEAD_URI = "udp://127.0.0.1:9"


def _abridge(payload: object, n: int = 60) -> str:
    if payload is None:
        return "(no file)"
    if isinstance(payload, bytes):
        text = repr(payload[:24]) + ("…" if len(payload) > 24 else "")
    else:
        text = str(payload).replace("\n", "⏎")
    text = text if len(text) <= n else text[:n] + "…"
    return "`" + text.replace("|", "\\|").replace("`", "'") + "`"


def _run(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            rc = main(argv)
        except SystemExit as exc:
            rc = int(exc.code or 0)
    lines = [ln.strip() for ln in err.getvalue().splitlines() if ln.strip()]
    return rc, (" ⏎ ".join(lines) if lines else "(no message)")


def rows() -> list[str]:
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)

        def file(name: str, payload: object) -> str:
            p = d / name
            if isinstance(payload, bytes):
                p.write_bytes(payload)
            elif payload is not None:
                p.write_text(str(payload), encoding="utf-8")
            return str(p)

        groups = [(C.MISSIONS, "mission.toml", lambda f: ["fly", f, "--uri", DEAD_URI,
                                                          "--out", str(d / "out")], "`cfindi fly`"),
                  (C.PARAM_FILES, "indi.toml", lambda f: ["params", "upload", f, "--uri", DEAD_URI],
                   "`cfindi params upload`"),
                  (C.LOGS, "flight.csv", lambda f: ["estimate", "effectiveness", f, "--no-plots"],
                   "`cfindi estimate effectiveness`")]
        for cases, fname, argv, where in groups:
            for name, payload, _expect in cases:
                rc, msg = _run(argv(file(fname, payload)))
                msg = msg.replace(str(d) + "/", "")
                out.append(f"| `{name}` | {_abridge(payload)} | {where} | {rc} | {_abridge(msg, 200)} |")
                (d / fname).unlink(missing_ok=True)
        for name, args, _expect in C.CLI_ARGS:
            rc, msg = _run([a.replace("{uri}", DEAD_URI) for a in args])
            out.append(f"| `{name}` | `cfindi {' '.join(args)}` | CLI | {rc} | {_abridge(msg, 200)} |")
    for name, pname, value, expect in C.PARAM_VALUES:
        out.append(f"| `{name}` | `{pname} = {value!r}` | `Vehicle.params.set` (connected) | "
                   f"ParamError | contains `{expect}` |")
    return out


if __name__ == "__main__":
    print("| case | input (abridged) | where | exit | message (stderr) |")
    print("|---|---|---|---|---|")
    print("\n".join(rows()))
    sys.exit(0)
