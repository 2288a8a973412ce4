"""Pack requested firmware log variables into log blocks and report the link budget.

Limits (fw ``log.c`` / cflib ``log.py``): a block carries at most 26 data bytes
(:data:`MAX_BLOCK_BYTES`), its period is a multiple of 10 ms between 10 and 2540 ms (so at most
100 Hz), at most 16 blocks and 128 variables per vehicle. The planner substitutes the compact
``stateEstimateZ.*`` int16/uint32 variants for the float ``stateEstimate.*`` variables when the
vehicle has them (halving the bytes, so position + velocity + acceleration + attitude fit in ONE
block at 100 Hz: no cross-block alignment), and bin-packs the rest first-fit-decreasing.

Pure functions on plain data: unit-testable without a vehicle.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from cfindi.errors import ConfigError

MAX_BLOCK_BYTES = 26
MAX_BLOCKS = 16
MAX_VARIABLES = 128
MAX_RATE_HZ = 100.0
MIN_PERIOD_MS = 10
MAX_PERIOD_MS = 2540

#: Sizes of cflib's log C-type strings (cflib ``LogTocElement.types``).
CTYPE_SIZE: dict[str, int] = {
    "uint8_t": 1, "int8_t": 1, "uint16_t": 2, "int16_t": 2, "FP16": 2,
    "uint32_t": 4, "int32_t": 4, "float": 4,
}

#: Conservative planning figures for the downlink [packets/s] (log data + echoes). Radio: the
#: Crazyradio PA carries downlink data only in ack payloads; ~500/s is a safe planning value, not a
#: measured limit. UDP (mock on loopback): far above anything the firmware limits allow.
DOWNLINK_BUDGET: dict[str, float] = {"radio": 500.0, "udp": 5000.0}
PING_RATE_HZ = 10.0  # cflib link_statistics latency ping, uplink + echoed downlink


@dataclass(frozen=True)
class Substitution:
    """A compact variable that replaces one or more float variables.

    Attributes:
        requested: the float names it replaces (e.g. ``("stateEstimate.qx", ..., "qw")``).
        fetched: the compact firmware variable (e.g. ``"stateEstimateZ.quat"``).
        decode: raw compact value -> tuple of values in the *requested* variables' units.
    """

    requested: tuple[str, ...]
    fetched: str
    decode: Callable[[float], tuple[float, ...]]


@dataclass(frozen=True)
class BlockPlan:
    """One log block: variables ``(fw_name, ctype)`` in wire order, period [ms]."""

    name: str
    period_ms: int
    variables: tuple[tuple[str, str], ...]

    @property
    def nbytes(self) -> int:
        """Data bytes per packet (<= 26)."""
        return sum(CTYPE_SIZE[c] for _, c in self.variables)

    @property
    def rate_hz(self) -> float:
        """Packets per second this block produces."""
        return 1000.0 / self.period_ms


@dataclass(frozen=True)
class TelemetryPlan:
    """Blocks for one subscription plus the decoding from fetched to requested names."""

    names: tuple[str, ...]
    blocks: tuple[BlockPlan, ...]
    substitutions: tuple[Substitution, ...] = ()
    direct: tuple[str, ...] = ()

    @property
    def packets_per_s(self) -> float:
        return sum(b.rate_hz for b in self.blocks)

    @property
    def bytes_per_s(self) -> float:
        """Downlink bytes/s including the 1 header + 1 block id + 3 timestamp bytes."""
        return sum(b.rate_hz * (b.nbytes + 5) for b in self.blocks)

    @property
    def n_variables(self) -> int:
        return sum(len(b.variables) for b in self.blocks)

    def decode(self, raw: Mapping[str, float]) -> dict[str, float]:
        """Fetched values (fw names, any subset) -> requested values (requested names)."""
        out: dict[str, float] = {}
        for name in self.direct:
            if name in raw:
                out[name] = float(raw[name])
        for sub in self.substitutions:
            if sub.fetched in raw:
                for n, v in zip(sub.requested, sub.decode(raw[sub.fetched])):
                    if n in self.names:
                        out[n] = float(v)
        return out

    def to_dict(self) -> dict:
        return {
            "names": list(self.names),
            "blocks": [
                {"name": b.name, "period_ms": b.period_ms, "bytes": b.nbytes,
                 "variables": [v for v, _ in b.variables]} for b in self.blocks],
            "substituted": {s.fetched: list(s.requested) for s in self.substitutions},
            "packets_per_s": self.packets_per_s,
            "bytes_per_s": self.bytes_per_s,
        }


def period_for_rate(rate_hz: float) -> int:
    """Log period [ms] (multiple of 10) closest to ``rate_hz``; raises ConfigError if impossible."""
    if not math.isfinite(rate_hz) or rate_hz <= 0:
        raise ConfigError(f"telemetry rate must be a positive number of Hz, got {rate_hz!r}")
    if rate_hz > MAX_RATE_HZ + 1e-9:
        raise ConfigError(f"telemetry rate {rate_hz} Hz exceeds the firmware maximum of 100 Hz")
    period = int(round(1000.0 / rate_hz / 10.0)) * 10
    return min(max(period, MIN_PERIOD_MS), MAX_PERIOD_MS)


def plan_blocks(
    names: Sequence[str],
    toc: Mapping[str, str],
    *,
    rate_hz: float,
    substitutions: Sequence[Substitution] = (),
    prefer_compact: bool = True,
    label: str = "cfindi",
    blocks_in_use: int = 0,
    variables_in_use: int = 0,
) -> TelemetryPlan:
    """Pack ``names`` into blocks of <= 26 bytes at ``rate_hz``.

    Args:
        names: firmware log names ``"group.name"`` as the caller wants them delivered.
        toc: log TOC of the vehicle, name -> cflib ctype string.
        rate_hz: sample rate [Hz] (<= 100; rounded to a 10 ms period).
        substitutions: compact variants usable in place of float variables.
        prefer_compact: use a substitution whenever its compact variable is in the TOC.
        label: prefix of the block names.
        blocks_in_use, variables_in_use: already allocated on the vehicle (other subscriptions).

    Raises:
        ConfigError: unknown names, a rate above 100 Hz, or the 16-block/128-variable limits.
    """
    names = tuple(dict.fromkeys(names))
    if not names:
        raise ConfigError("no telemetry variables requested")
    period = period_for_rate(rate_hz)
    subs_used: list[Substitution] = []
    covered: set[str] = set()
    if prefer_compact:
        for sub in substitutions:
            hit = [n for n in sub.requested if n in names and n not in covered]
            if hit and sub.fetched in toc:
                subs_used.append(sub)
                covered.update(hit)
    direct = tuple(n for n in names if n not in covered)
    unknown = [n for n in direct if n not in toc]
    if unknown:
        # a float name may be missing while its compact form exists: substitute even if not preferred
        still: list[str] = []
        for n in unknown:
            sub = next((s for s in substitutions if n in s.requested and s.fetched in toc), None)
            if sub is None:
                still.append(n)
            else:
                if sub not in subs_used:
                    subs_used.append(sub)
                covered.add(n)
        if still:
            raise ConfigError(f"log variables not in the vehicle's TOC: {', '.join(still)}")
        direct = tuple(n for n in names if n not in covered)
    items: list[tuple[str, str]] = [(s.fetched, toc[s.fetched]) for s in subs_used]
    items += [(n, toc[n]) for n in direct]
    for n, c in items:
        if c not in CTYPE_SIZE:
            raise ConfigError(f"log variable {n} has unsupported type {c!r}")
    # first-fit decreasing; stable for equal sizes so the wire order follows the request order
    order = sorted(range(len(items)), key=lambda i: -CTYPE_SIZE[items[i][1]])
    bins: list[list[tuple[str, str]]] = []
    used: list[int] = []
    for i in order:
        size = CTYPE_SIZE[items[i][1]]
        for b, u in enumerate(used):
            if u + size <= MAX_BLOCK_BYTES:
                bins[b].append(items[i])
                used[b] += size
                break
        else:
            bins.append([items[i]])
            used.append(size)
    if blocks_in_use + len(bins) > MAX_BLOCKS:
        raise ConfigError(
            f"telemetry needs {len(bins)} log blocks, {MAX_BLOCKS - blocks_in_use} are free "
            f"(firmware limit {MAX_BLOCKS})")
    if variables_in_use + len(items) > MAX_VARIABLES:
        raise ConfigError(f"telemetry needs {len(items)} log variables, firmware limit {MAX_VARIABLES}")
    blocks = tuple(
        BlockPlan(f"{label}-{k}", period, tuple(b)) for k, b in enumerate(bins))
    return TelemetryPlan(names=names, blocks=blocks, substitutions=tuple(subs_used), direct=direct)


@dataclass(frozen=True)
class LinkBudget:
    """Packets/s the planned flight needs on each direction of the link, against a budget."""

    downlink_packets_per_s: float
    uplink_packets_per_s: float
    downlink_bytes_per_s: float
    budget_packets_per_s: float
    blocks: int
    variables: int
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def ok(self) -> bool:
        return (self.downlink_packets_per_s <= self.budget_packets_per_s
                and self.blocks <= MAX_BLOCKS and self.variables <= MAX_VARIABLES)

    def to_dict(self) -> dict:
        return {
            "downlink_packets_per_s": self.downlink_packets_per_s,
            "uplink_packets_per_s": self.uplink_packets_per_s,
            "downlink_bytes_per_s": self.downlink_bytes_per_s,
            "budget_packets_per_s": self.budget_packets_per_s,
            "log_blocks": self.blocks, "log_variables": self.variables,
            "ok": self.ok, "notes": list(self.notes),
        }

    def summary(self) -> str:
        state = "OK" if self.ok else "OVER BUDGET"
        return (f"link budget {state}: downlink {self.downlink_packets_per_s:.0f} pkt/s "
                f"({self.downlink_bytes_per_s / 1000:.1f} kB/s) of {self.budget_packets_per_s:.0f}, "
                f"uplink {self.uplink_packets_per_s:.0f} pkt/s, {self.blocks}/{MAX_BLOCKS} blocks, "
                f"{self.variables}/{MAX_VARIABLES} variables")


def link_budget(plans: Sequence[TelemetryPlan], *, setpoint_rate_hz: float, kind: str = "radio") -> LinkBudget:
    """Budget of a flight: all telemetry plans + the setpoint stream + cflib's 10 Hz ping."""
    down = sum(p.packets_per_s for p in plans) + PING_RATE_HZ
    up = setpoint_rate_hz + PING_RATE_HZ
    notes = []
    if kind == "radio":
        notes.append("radio: downlink rides on ack payloads; budget is a conservative planning figure")
    return LinkBudget(
        downlink_packets_per_s=down,
        uplink_packets_per_s=up,
        downlink_bytes_per_s=sum(p.bytes_per_s for p in plans) + PING_RATE_HZ * 10,
        budget_packets_per_s=DOWNLINK_BUDGET.get(kind, DOWNLINK_BUDGET["radio"]),
        blocks=sum(len(p.blocks) for p in plans),
        variables=sum(p.n_variables for p in plans),
        notes=tuple(notes),
    )
