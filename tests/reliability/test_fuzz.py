"""Fuzz the mock over real UDP: no crash, no stuck state, echo and a fresh cflib connect after.

CI subset: 20 000 packets (seeded); the full run (>= 10^5) is
``python -m cfindi.reliability fuzz --packets 100000`` (docs/reliability.md).
"""
from __future__ import annotations

from cfindi.reliability.fuzz import FAULT_PARAMS, _excluded, packet_stream, run_fuzz

CORPUS = [bytes((0x5C, 0x00, 0x01)), bytes((0x30,)) + bytes(14), b"\xf0\x01\x02"]


def test_packet_stream_is_seeded_and_covers_every_port_channel_and_length():
    a = list(packet_stream(CORPUS, 5000, seed=3))
    b = list(packet_stream(CORPUS, 5000, seed=3))
    c = list(packet_stream(CORPUS, 5000, seed=4))
    assert a == b and a != c
    data = [d for _, d in a]
    headers = {(d[0] >> 4, d[0] & 3) for d in data if d}
    assert headers == {(p, ch) for p in range(16) for ch in range(4)}
    assert any(len(d) == 0 for d in data) and any(len(d) == 1 for d in data)
    assert any(len(d) > 31 for d in data) and max(len(d) for d in data) <= 100
    assert {k for k, _ in a} >= {"mut-truncate", "mut-extend", "mut-header", "random",
                                 "structured", "floats", "oversize"}


def test_fault_parameter_writes_are_the_only_exclusion():
    ids = {7, 8}
    assert _excluded(bytes((0x22, 7, 0, 1, 0, 0, 0)), ids)  # param write of a fault param
    assert not _excluded(bytes((0x22, 9, 0, 1)), ids)  # any other param write is fuzzed
    assert _excluded(bytes((0x23, 0)) + b"sim\0lossIn\0", ids)
    assert not _excluded(bytes((0x52, 7, 0)), ids)  # same bytes on another port
    assert len(FAULT_PARAMS) == 7


def test_fuzz_20k_packets_no_crash_no_stuck_state_then_cflib_connects(numbers):
    r = run_fuzz(20000, seed=7)
    numbers("fuzz_ci", r)
    assert r["packets"] == 20000 and r["corpus_datagrams"] > 100  # real cflib session captured
    assert r["mock_received"] >= r["packets"]  # every datagram reached the handlers
    assert r["stuck_syncs"] == 0, "an echo sync went unanswered during the fuzz"
    assert r["handler_errors"] == [], r["handler_errors"][:1]
    assert r["sim_advanced_s"] > 0.1  # the loop still runs the simulation
    assert r["echo_after"] is True
    assert r["fresh_cflib_connect_s"] < 5.0 and r["param_read_after"] == "1"
    assert r["toc_crc_unchanged"] is True
    assert r["log_samples_after"] >= 10  # a new log block streams
    assert r["takeoff_altitude_after_m"] > 0.3, r["vehicle_after_takeoff"]
