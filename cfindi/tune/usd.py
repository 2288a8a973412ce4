"""The µSD-deck path of the identification stage ("or reading a µSD log when the
vehicle has the deck").

With the deck (``deck.bcUSD`` = 1 and ``usd.logging`` in the TOC) the identification flight is
also logged on the card at the deck's rate (500 Hz on the mock, firmware ``usddeck.c``):
``usd.logging`` is set to 1 before the flight and to 0 after landing (the firmware closes the
file). ``--usd DIR`` names where the card's files are read: for the mock the folder it writes
(``cfindi mock --usd-dir DIR``), for a real Crazyflie a folder the user copies the card's files
into after landing (the tune asks and waits when it can ask, ``usd_ready`` callback). The new
file is the one that was not in DIR before the flight (a FAT card without a clock gives no
usable modification time). No deck, no ``--usd`` or no new file: the 100 Hz radio log is used
and the report says why.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

from cfindi.fw import ident_names as FN


def deck_present(ptoc: dict, get: Callable[[str], Any]) -> bool:
    """The vehicle reports a working µSD deck (the param TOC and values)."""
    if FN.USD_DECK not in ptoc or FN.USD_LOGGING not in ptoc:
        return False
    if int(get(FN.USD_DECK)) != 1:
        return False
    return FN.USD_CAN_LOG not in ptoc or int(get(FN.USD_CAN_LOG)) != 0


def snapshot(folder: Path | None) -> dict[str, tuple[int, float]]:
    """Name -> (size, mtime) of the files in ``folder`` (empty if none)."""
    if folder is None or not Path(folder).is_dir():
        return {}
    return {p.name: (p.stat().st_size, p.stat().st_mtime)
            for p in Path(folder).iterdir() if p.is_file()}


def new_log(folder: Path | None, before: dict[str, tuple[int, float]]) -> Path | None:
    """The µSD log that appeared (or changed) in ``folder`` since ``before``, else None; of
    several the largest (the firmware writes one file per logging session)."""
    from cfindi.logs.usdlog import MAGIC

    now = snapshot(folder)
    cand = []
    for name, st in now.items():
        if before.get(name) == st or name == "config.txt":
            continue
        p = Path(folder) / name
        try:
            with open(p, "rb") as fh:
                if fh.read(1) != bytes([MAGIC]):
                    continue
        except OSError:
            continue
        cand.append((st[0], p))
    return max(cand)[1] if cand else None


def start_logging(v) -> None:
    v.params.set(FN.USD_LOGGING, 1)


def stop_logging(v) -> None:
    """Stop (the firmware closes the file with its CRC). Errors are left to the caller."""
    v.params.set(FN.USD_LOGGING, 0)
