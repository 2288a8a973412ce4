"""cfclient CSV and micro-SD (usdlog) readers, on files generated here."""
from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest

from cfindi.errors import LogFormatError
from cfindi.logs import read_log, read_usdlog_events, write_usdlog


def test_cfclient_csv_read_as_is(tmp_path):
    # exactly what cfclient's LogWriter writes: "Timestamp" in ms, str() of the values
    p = tmp_path / "Stabilizer-20260812T10-11-12.csv"
    lines = ["Timestamp,stabilizer.roll,stabilizer.pitch,gyro.x"]
    for k in range(50):
        lines.append(f"{123450 + 10 * k},{0.5 * k},{-0.25},{int(k)}")
    p.write_text("\n".join(lines) + "\n")
    log = read_log(p)
    assert log.kind == "cfclient" and len(log) == 50
    np.testing.assert_allclose(log.time[:2], [123.45, 123.46])
    assert log.meta.blocks[0].name == "Stabilizer" and log.meta.blocks[0].period_ms == 10.0
    assert log.meta.units["gyro.x"] == "deg/s"
    assert log["stabilizer.roll"][4] == 2.0


def _two_events(version: int):
    t = np.arange(200) * 0.002 + 1.0
    X = np.column_stack([np.sin(t), np.cos(t), (t * 1000).astype(int) % 30000])
    vars_ = [("gyro.x", "f"), ("acc.z", "f"), ("motor.m1", "H")]
    t2 = np.array([1.1, 1.2])
    X2 = np.array([[7], [8]])
    return {"fixedFrequency": (vars_, t, X), "myEvent": ([("sys.isFlying", "B")], t2, X2)}, t, X


@pytest.mark.parametrize("version", [1, 2])
def test_usdlog_round_trip(tmp_path, version):
    events, t, X = _two_events(version)
    p = write_usdlog(tmp_path / "log00", events, version=version)
    raw = p.read_bytes()
    assert raw[0] == 0xBC and struct.unpack("<HH", raw[1:5]) == (version, 2)
    assert zlib.crc32(raw[:-4]) == struct.unpack("<I", raw[-4:])[0]
    log = read_log(p)
    assert log.kind == "usdlog" and not log.truncated
    assert log.meta.blocks[0].name == "fixedFrequency"
    tol = 1e-3 if version == 1 else 1e-6        # v1 stamps are whole milliseconds
    np.testing.assert_allclose(log.time, t, atol=tol)
    np.testing.assert_allclose(log["gyro.x"], X[:, 0], rtol=1e-6)   # float32
    np.testing.assert_array_equal(log["motor.m1"], X[:, 2])
    ev = read_usdlog_events(p)
    np.testing.assert_array_equal(ev.data["myEvent"]["sys.isFlying"], [7, 8])
    assert ev.types["fixedFrequency"]["motor.m1"] == "H"


def test_usdlog_truncated_file_keeps_complete_records(tmp_path):
    events, t, _ = _two_events(2)
    p = write_usdlog(tmp_path / "log01", events)
    raw = p.read_bytes()
    cut = tmp_path / "log01cut"
    cut.write_bytes(raw[: len(raw) - 4 - 3 * 22 - 5])   # lose the CRC and a bit more
    log = read_log(cut)
    assert log.truncated and 190 <= len(log) < 200
    with pytest.raises(LogFormatError, match="CRC"):
        read_usdlog_events(cut, strict=True)


@pytest.mark.parametrize("blob, match", [
    (b"\xbc\x07\x00\x01\x00", "version 7"),
    (b"\x00\x01\x02", "first column|magic|header"),
    (b"\xbc\x02\x00\x01\x00\x01\x00ev\x00\x01\x00gyro.x(z)\x00", "bad variable spec"),
])
def test_usdlog_bad_files(tmp_path, blob, match):
    p = tmp_path / "bad.bin"
    p.write_bytes(blob)
    with pytest.raises(LogFormatError, match=match):
        read_log(p)


def test_merge_cfclient_blocks(tmp_path):
    from cfindi.logs import merge_logs

    a = tmp_path / "Gyro-20260812T10-11-12.csv"
    b = tmp_path / "Cmd-20260812T10-11-12.csv"
    a.write_text("Timestamp,gyro.x\n" + "".join(f"{1000 + 10 * k},{k}\n" for k in range(20)))
    b.write_text("Timestamp,controller.cmd_roll\n" + "".join(f"{1005 + 10 * k},{-k}\n"
                                                            for k in range(20)))
    m = merge_logs([read_log(a), read_log(b)])
    assert len(m) == 40 and [x.name for x in m.meta.blocks] == ["Gyro", "Cmd"]
    t, X = m.uniform(["gyro.x", "controller.cmd_roll"], 100.0)
    np.testing.assert_allclose(X[:, 0], (t - 1.0) * 100.0, atol=1e-9)
    with pytest.raises(LogFormatError, match="already in another log"):
        merge_logs([read_log(a), read_log(a)])
