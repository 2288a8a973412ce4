"""Swarm preflight: the shared link budget per radio, and where the vehicles really stand.

Several Crazyflies on one Crazyradio (``radio://0/80/2M/E7E7E7E701``, ``...02``: same dongle,
one channel, different addresses) share it: the dongle talks to one address at a time and a
vehicle's downlink only rides on the acks of its own uplink packets (cflib 0.1.34
``radiodriver.py``: one ``_SharedRadio`` thread per dongle serialises every link's
``send_packet``, each link waits for its ack). So the radio's planning figure
(:data:`cfindi.link.planner.DOWNLINK_BUDGET`, packets/s) bounds the EXCHANGES of all of its
vehicles: each vehicle needs max(uplink, downlink) of them per second. Each UDP mock has a link
of its own (``cfindi mock --radio-budget`` models a shared radio in the mock).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cfindi.errors import ConfigError
from cfindi.fw import link_names as N
from cfindi.link.backend import budget_kind
from cfindi.link.planner import DOWNLINK_BUDGET, link_budget
from cfindi.offboard.controller import STATE_VARS, decode_state


def radio_of(uri: str) -> str:
    """The physical link a URI uses: ``radio://N`` (dongle N, shared), else the URI itself."""
    if uri.startswith("radio://"):
        return "radio://" + uri[len("radio://"):].split("/")[0]
    return uri


@dataclass(frozen=True)
class SharedBudget:
    """Per physical link: vehicles, downlink/uplink packets/s they need, the budget."""

    links: dict[str, dict]

    @property
    def ok(self) -> bool:
        return all(v["ok"] for v in self.links.values())

    def lines(self) -> list[str]:
        out = []
        for link, v in self.links.items():
            n = len(v["vehicles"])
            share = "shared by " if n > 1 else ""
            out.append(f"link {link} ({share}{', '.join(v['vehicles'])}): downlink "
                       f"{v['downlink_packets_per_s']:.0f} of {v['budget_packets_per_s']:.0f} "
                       f"pkt/s, uplink {v['uplink_packets_per_s']:.0f} pkt/s"
                       + (f", exchanges {v['exchanges_per_s']:.0f} of "
                          f"{v['budget_packets_per_s']:.0f}/s "
                          f"({v['budget_packets_per_s'] / n:.0f}/s per vehicle)" if n > 1 else "")
                       + ("" if v["ok"] else "  OVER BUDGET: lower telemetry_rate_hz or use "
                                             "another radio"))
        return out


def shared_budget(vehicles: dict[str, tuple[str, dict]]) -> SharedBudget:
    """``{name: (uri, per-vehicle LinkBudget.to_dict())}`` -> the budget of each physical link."""
    links: dict[str, dict] = {}
    for name, (uri, b) in vehicles.items():
        key = radio_of(uri)
        e = links.setdefault(key, {"vehicles": [], "downlink_packets_per_s": 0.0,
                                   "uplink_packets_per_s": 0.0,
                                   "budget_packets_per_s": DOWNLINK_BUDGET[budget_kind(uri)]})
        e["vehicles"].append(name)
        e["downlink_packets_per_s"] += b["downlink_packets_per_s"]
        e["uplink_packets_per_s"] += b["uplink_packets_per_s"]
        # an exchange is one vehicle's: one uplink packet (or null poll) + its ack, which
        # carries at most one downlink packet of THAT vehicle
        e["exchanges_per_s"] = e.get("exchanges_per_s", 0.0) + max(
            b["downlink_packets_per_s"], b["uplink_packets_per_s"])
    for e in links.values():
        e["ok"] = e["exchanges_per_s"] <= e["budget_packets_per_s"]
    return SharedBudget(links)


def vehicle_budget(v, rate_hz: float) -> dict:
    """The single-vehicle budget of the flight loop's telemetry + setpoints (as the mission
    runner plans it) on connected vehicle ``v``."""
    plans = [v.telemetry.plan(STATE_VARS, rate_hz)]
    if all(n in v.telemetry.toc() for n in N.SIM_POS):  # the runner also logs the mock's truth
        plans.append(v.telemetry.plan(N.SIM_POS, rate_hz))
    return link_budget(plans, setpoint_rate_hz=rate_hz, kind=budget_kind(v.uri)).to_dict()


def read_position(v, timeout: float = 2.0) -> np.ndarray:
    """One estimated position NED [m] of connected vehicle ``v`` (a short 20 Hz subscription)."""
    stream = v.telemetry.subscribe(STATE_VARS, 20.0, name="swarm-preflight", timeout=timeout)
    try:
        s = stream.wait_next(0, timeout)
        if s is None:
            raise ConfigError(f"{v.uri}: no state estimate within {timeout:g} s")
        return np.asarray(decode_state(s.values).pos, float)
    finally:
        stream.stop()


def check_positions(est: dict[str, np.ndarray], starts: dict[str, tuple[float, float, float]],
                    start_tol: float, min_sep: float) -> list[str]:
    """Problems of the estimated start positions (empty: all good): a vehicle not where the
    mission says, or two closer than ``min_sep`` [m]."""
    bad = []
    for n, p in est.items():
        d = float(np.linalg.norm(p[:2] - np.asarray(starts[n][:2])))
        if not math.isfinite(d) or d > start_tol:
            bad.append(f"{n} is at {np.round(p, 2).tolist()}, {d:.2f} m from its start "
                       f"{list(starts[n])} (tolerance {start_tol:g} m)")
    names = list(est)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            d = float(np.linalg.norm(est[a] - est[b]))
            if d < min_sep:
                bad.append(f"{a} and {b} stand {d:.2f} m apart (< min_separation {min_sep:g} m)")
    return bad
