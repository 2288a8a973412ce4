"""Seeded CRTP fuzzing of a running mock over real UDP on 127.0.0.1.

Corpus: the datagrams unmodified cflib sends during a real session (connect with TOC and
parameter download, log blocks, parameter writes, every setpoint type, high-level commander,
supervisor, localization, memory, link-quality pings), captured by a transparent UDP proxy
between cflib and the mock (:func:`capture_session`).

Packets (:func:`packet_stream`, deterministic for a seed): mutations of corpus datagrams (bit
flips, byte overwrites, truncation down to nothing, oversize extension up to 100 bytes, header
rewrites to every port/channel/link-bit combination, splices), structured packets (a command
byte + random payload on a random port/channel), pure random datagrams (0..40 bytes), packets
carrying NaN/inf/extreme floats, and oversize datagrams (31..100 bytes; the firmware's limit is
1 + 30).

Excluded on purpose (and only these): writes of the mock-only fault-injection parameters
(``sim.lossIn/lossOut/dupIn/dupOut/latencyMs/jitterMs/silentMs``): they make the mock's link lossy
or silent *by design*, which is fault injection, not robustness.

Flow control: after every ``batch`` packets an echo with a unique tag is sent and its reply
awaited (``sync_timeout``); a missing reply is a *stuck* event. :func:`run_fuzz` then checks
that the server caught no handler exception, the simulation still advances, echo answers
byte-exactly, and a fresh, unmodified cflib connection reaches ``fully_connected``.
"""
from __future__ import annotations

import math
import random
import select
import socket
import struct
import threading
import time
import warnings
from collections.abc import Iterator
from typing import Any

#: mock-only fault parameters a fuzz packet must not write (see module docstring)
FAULT_PARAMS = ("sim.lossIn", "sim.lossOut", "sim.dupIn", "sim.dupOut", "sim.latencyMs",
                "sim.jitterMs", "sim.silentMs")
_FLOATS = (math.nan, math.inf, -math.inf, 3.4e38, -3.4e38, 1e-45, 0.0, -0.0, 65535.0)


class _Proxy:
    """Transparent UDP proxy client <-> mock that records the client's datagrams."""

    def __init__(self, target: tuple[str, int]) -> None:
        self.target = target
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind(("127.0.0.1", 0))
        self.client: tuple | None = None
        self.captured: list[bytes] = []
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, name="fuzz-proxy", daemon=True)
        self._t.start()

    @property
    def uri(self) -> str:
        return "udp://127.0.0.1:%d" % self.front.getsockname()[1]

    def _run(self) -> None:
        while not self._stop.is_set():
            r, _, _ = select.select([self.front, self.back], [], [], 0.05)
            for s in r:
                try:
                    data, addr = s.recvfrom(2048)
                except OSError:
                    continue
                if s is self.front:
                    self.client = addr
                    self.captured.append(data)
                    self.back.sendto(data, self.target)
                elif self.client is not None:
                    self.front.sendto(data, self.client)

    def close(self) -> None:
        self._stop.set()
        self._t.join(2.0)
        self.front.close()
        self.back.close()


def _connect(uri: str, timeout: float = 10.0):
    from cflib.crazyflie import Crazyflie

    cf = Crazyflie(rw_cache=None)
    ev = threading.Event()
    failed: list[str] = []
    cf.fully_connected.add_callback(lambda _u: ev.set())
    cf.connection_failed.add_callback(lambda _u, msg: (failed.append(msg), ev.set()))
    t0 = time.perf_counter()
    cf.open_link(uri)
    if not ev.wait(timeout) or failed:
        cf.close_link()
        raise RuntimeError(f"cflib did not connect to {uri}: {failed or 'timeout'}")
    return cf, time.perf_counter() - t0


def capture_session(mock_addr: tuple[str, int]) -> list[bytes]:
    """Run a real cflib session through a recording proxy; returns the distinct datagrams."""
    import cflib.crtp
    from cflib.crazyflie.log import LogConfig

    cflib.crtp.init_drivers()
    proxy = _Proxy(mock_addr)
    try:
        cf, _ = _connect(proxy.uri)
        try:
            got = threading.Event()
            conf = LogConfig("fuzzcap", period_in_ms=10)
            for n in ("stateEstimate.x", "stateEstimate.z", "stabilizer.roll", "pm.vbat"):
                conf.add_variable(n, "float")
            conf.data_received_cb.add_callback(lambda *a: got.set())
            cf.log.add_config(conf)
            conf.start()
            got.wait(3.0)
            conf.stop()
            conf.delete()
            done = threading.Event()
            cf.param.add_update_callback(group="ctrlINDI", name="g1_p", cb=lambda *a: done.set())
            cf.param.set_value("ctrlINDI.g1_p", 0.0066)
            done.wait(2.0)
            cf.param.request_param_update("stabilizer.controller")
            cf.commander.send_setpoint(0.0, 0.0, 0.0, 0)
            cf.commander.send_setpoint(1.0, -2.0, 3.0, 20000)
            cf.commander.send_position_setpoint(0.1, 0.2, 0.3, 10.0)
            cf.commander.send_velocity_world_setpoint(0.1, 0.0, 0.0, 5.0)
            cf.commander.send_zdistance_setpoint(1.0, 2.0, 3.0, 0.4)
            cf.commander.send_hover_setpoint(0.1, 0.1, 5.0, 0.4)
            cf.commander.send_full_state_setpoint((0, 0, 0.5), (0, 0, 0), (0, 0, 0),
                                                  (0, 0, 0, 1), 0, 0, 0)
            cf.commander.send_stop_setpoint()
            cf.commander.send_notify_setpoint_stop()
            hl = cf.high_level_commander
            hl.takeoff(0.5, 1.0)
            hl.go_to(0.2, 0.0, 0.5, 0.0, 1.0)
            hl.land(0.0, 1.0)
            hl.stop()
            hl.start_trajectory(1, 1.0)
            hl.define_trajectory(1, 0, 2)
            cf.supervisor.send_arming_request(True)
            cf.supervisor.send_crash_recovery_request()
            cf.extpos.send_extpos(0.1, 0.2, 0.3)
            cf.extpos.send_extpose(0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0)
            with warnings.catch_warnings():  # the legacy ports are part of the corpus
                warnings.simplefilter("ignore", DeprecationWarning)
                cf.loc.send_emergency_stop_watchdog()
                cf.platform.send_arming_request(False)
            mems = cf.mem.get_mems(0x12) if hasattr(cf.mem, "get_mems") else []
            if mems:
                ev = threading.Event()
                mems[0].read_data(lambda *a: ev.set()) if hasattr(mems[0], "read_data") else None
                ev.wait(1.0)
        finally:
            cf.close_link()
    finally:
        proxy.close()
    seen: dict[bytes, None] = {}
    for d in proxy.captured:
        seen.setdefault(d, None)
    return list(seen)


def _excluded(d: bytes, fault_ids: set[int]) -> bool:
    if len(d) < 1:
        return False
    port, ch = d[0] >> 4, d[0] & 0x03
    if port != 2:
        return False
    if ch == 2 and len(d) >= 3 and struct.unpack_from("<H", d, 1)[0] in fault_ids:
        return True
    return ch == 3 and b"sim" in d  # set-by-name into the sim group


def packet_stream(corpus: list[bytes], n: int, seed: int,
                  fault_ids: set[int] = frozenset()) -> Iterator[tuple[str, bytes]]:
    """``n`` (kind, datagram) pairs, deterministic for ``seed``."""
    rng = random.Random(seed)
    corpus = [c for c in corpus if c] or [b"\xf3"]
    made = 0
    while made < n:
        r = rng.random()
        base = bytearray(rng.choice(corpus))
        if r < 0.45:
            op = rng.randrange(7)
            kind = ("mut-bitflip", "mut-byte", "mut-truncate", "mut-extend", "mut-header",
                    "mut-splice", "mut-multi")[op]
            if op == 0:
                for _ in range(rng.randrange(1, 4)):
                    i = rng.randrange(len(base))
                    base[i] ^= 1 << rng.randrange(8)
            elif op == 1:
                base[rng.randrange(len(base))] = rng.randrange(256)
            elif op == 2:
                base = base[:rng.randrange(len(base))]
            elif op == 3:
                base += rng.randbytes(rng.randrange(1, 101 - min(len(base), 100)))
            elif op == 4:
                base[0] = rng.randrange(256)
            elif op == 5:
                other = rng.choice(corpus)
                base = base[:rng.randrange(len(base) + 1)] + other[rng.randrange(len(other)):]
            else:
                for _ in range(rng.randrange(2, 8)):
                    if base:
                        base[rng.randrange(len(base))] = rng.randrange(256)
            d = bytes(base)
        elif r < 0.65:
            kind = "structured"
            d = bytes((rng.randrange(16) << 4 | rng.randrange(16), rng.randrange(16))) \
                + rng.randbytes(rng.randrange(0, 30))
        elif r < 0.80:
            kind = "random"
            d = rng.randbytes(rng.randrange(0, 41))
        elif r < 0.92:
            kind = "floats"
            head = bytes((rng.choice((0x30, 0x70, 0x80, 0x60, 0x20, 0x90)) | rng.randrange(4),
                          rng.randrange(16)))
            d = head + b"".join(struct.pack("<f", rng.choice(_FLOATS))
                                for _ in range(rng.randrange(1, 8)))
        else:
            kind = "oversize"
            d = rng.randbytes(rng.randrange(31, 101))
        if _excluded(d, fault_ids):
            continue
        made += 1
        yield kind, d


def _drain_until(sock: socket.socket, tag: bytes, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return False
        r, _, _ = select.select([sock], [], [], left)
        if not r:
            return False
        while True:
            try:
                data = sock.recv(2048)
            except BlockingIOError:
                break
            if data == tag:
                return True


def fuzz_udp(addr: tuple[str, int], corpus: list[bytes], n: int, seed: int,
             fault_ids: set[int] = frozenset(), batch: int = 64,
             sync_timeout: float = 2.0) -> dict:
    """Send ``n`` fuzz datagrams with echo flow control; returns counts and stuck events."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setblocking(False)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    kinds: dict[str, int] = {}
    stuck, sent, syncs = 0, 0, 0
    t0 = time.perf_counter()
    try:
        for kind, d in packet_stream(corpus, n, seed, fault_ids):
            kinds[kind] = kinds.get(kind, 0) + 1
            try:
                sock.sendto(d, addr)
                sent += 1
            except BlockingIOError:
                select.select([], [sock], [], 1.0)
                sock.sendto(d, addr)
                sent += 1
            if sent % batch == 0:
                syncs += 1
                tag = b"\xf0" + b"SYNC" + struct.pack("<I", syncs)
                sock.sendto(tag, addr)
                if not _drain_until(sock, tag, sync_timeout):
                    stuck += 1
        syncs += 1  # final sync: every datagram sent has been processed
        tag = b"\xf0" + b"SYNC" + struct.pack("<I", syncs)
        sock.sendto(tag, addr)
        stuck += 0 if _drain_until(sock, tag, sync_timeout) else 1
    finally:
        sock.close()
    wall = time.perf_counter() - t0
    return {"packets": sent, "seed": seed, "kinds": kinds, "syncs": syncs,
            "stuck_syncs": stuck, "wall_s": wall, "packets_per_s": sent / wall}


def echo_ok(addr: tuple[str, int], timeout: float = 2.0) -> bool:
    """A byte-exact echo round trip (port 15, channel 0) from a fresh socket."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setblocking(False)
    try:
        tag = b"\xf0" + b"echo-after-fuzz" + bytes(range(10))
        sock.sendto(tag, addr)
        return _drain_until(sock, tag, timeout)
    finally:
        sock.close()


def run_fuzz(n: int, seed: int = 7, batch: int = 64) -> dict:
    """The whole campaign on a fresh in-process mock (realtime clock, real UDP)."""
    import cflib.crtp

    from cfindi.mock import MockCrazyflie

    cflib.crtp.init_drivers()
    out: dict[str, Any] = {}
    with MockCrazyflie(port=0, speed="realtime", seed=seed) as m:
        addr = ("127.0.0.1", m.port)
        crc0 = (m.core.log_toc.crc, m.core.param_toc.crc)
        ids = {e.ident for e in m.core.param_toc.entries if e.name in FAULT_PARAMS}
        corpus = capture_session(addr)
        out["corpus_datagrams"] = len(corpus)
        rx0 = m.server.rx_count
        out.update(fuzz_udp(addr, corpus, n, seed, ids, batch))
        out["mock_received"] = m.server.rx_count - rx0
        t_sim0 = m.sim_time
        threading.Event().wait(0.2)
        out["sim_advanced_s"] = m.sim_time - t_sim0
        out["echo_after"] = echo_ok(addr)
        cf, t_conn = _connect(m.uri)
        try:
            out["fresh_cflib_connect_s"] = t_conn
            out["param_read_after"] = cf.param.get_value("deck.bcFlow2")
            out.update(_still_flies(m, cf))
        finally:
            cf.close_link()
        out["toc_crc_unchanged"] = (m.core.log_toc.crc, m.core.param_toc.crc) == crc0
        out["log_blocks"] = m.server.call(lambda: len(m.core.logs.blocks))
        out["handler_errors"] = m.errors
    out["pass"] = bool(out["stuck_syncs"] == 0 and not out["handler_errors"] and out["echo_after"]
                       and out["toc_crc_unchanged"] and out["sim_advanced_s"] > 0.1
                       and out["log_samples_after"] >= 10 and out["takeoff_altitude_after_m"] > 0.3)
    return out


def _still_flies(m: Any, cf: Any) -> dict:
    """After the fuzz, through the fresh cflib link: a log block streams, the vehicle reboots
    (``sim.reboot``) and takes off with the high-level commander (no stuck state machine)."""
    from cflib.crazyflie.log import LogConfig

    n = [0]
    enough = threading.Event()
    conf = LogConfig("after", period_in_ms=10)
    conf.add_variable("stateEstimate.z", "float")

    def on(*_a) -> None:
        n[0] += 1
        if n[0] >= 10:
            enough.set()

    conf.data_received_cb.add_callback(on)
    cf.log.add_config(conf)
    conf.start()
    enough.wait(3.0)
    conf.stop()
    # the fuzz legitimately rewrote parameters (as it could on a real Crazyflie); a firmware
    # reboot resets them to their defaults, the mock's sim.reboot keeps them: restore first
    def restore() -> int:
        changed = 0
        for e in m.core.param_toc.entries:
            same = e.value == e.default or (e.value != e.value and e.default != e.default)
            if not e.readonly and not same:
                m.core.params.set(e, e.default)
                changed += 1
        return changed

    params_changed = m.server.call(restore)
    rebooted = threading.Event()
    cf.param.add_update_callback(group="sim", name="reboot", cb=lambda *a: rebooted.set())
    cf.param.set_value("sim.reboot", 1)
    rebooted.wait(2.0)
    deadline = time.monotonic() + 3.0  # the supervisor passes its checks and auto-arms
    while time.monotonic() < deadline and not m.read(lambda v: v.supervisor.can_fly):
        threading.Event().wait(0.02)
    cf.commander.send_notify_setpoint_stop()
    cf.high_level_commander.takeoff(0.5, 1.0)
    alt = 0.0
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and alt <= 0.3:
        threading.Event().wait(0.05)
        alt = m.read(lambda v: -float(v.x[0, 2]))
    why = m.read(lambda v: f"{v.supervisor.state.name} hl={v.hl.active} pwm={v.pwm}")
    cf.high_level_commander.stop()
    return {"vehicle_after_takeoff": why,"log_samples_after": n[0], "params_changed_by_fuzz": params_changed,
            "takeoff_altitude_after_m": alt}
