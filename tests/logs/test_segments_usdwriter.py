"""Gap segmentation (cfindi.logs.segments) and the streaming micro-SD writer
(cfindi.logs.usdwriter): behaviour the estimators and the mock rely on."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.errors import ConfigError, LogFormatError
from cfindi.fw import ident_names as FN
from cfindi.logs import FlightLog, LogMeta, merge_logs, read_log
from cfindi.logs.segments import find_gaps, segment_log
from cfindi.logs.usdwriter import (PRESETS, DropModel, UsdConfig, UsdStreamWriter,
                                   parse_config_txt)


def _log(t, **cols):
    return FlightLog(np.asarray(t, float), {k: np.asarray(v, float) for k, v in cols.items()},
                     LogMeta())


def test_segments_never_bridge_a_gap():
    t = np.arange(1000) * 0.002
    keep = np.ones(1000, bool)
    keep[400:406] = False                        # 6 dropped records (12 ms)
    y = np.where(t < 0.805, 0.0, 1.0)            # a step hidden inside the gap
    lg = _log(t[keep], a=y[keep])
    seg = segment_log(lg, ["a"])
    assert len(seg.gaps) == 1 and seg.gaps[0].missing == 6
    assert seg.gaps[0].duration == pytest.approx(0.012)
    (t1, x1), (t2, x2) = seg.segments
    assert t1[-1] == pytest.approx(0.798) and t2[0] == pytest.approx(0.812)
    # no sample is invented between 0.798 and 0.812: the step is not smeared into a ramp
    assert set(np.unique(np.concatenate([x1[:, 0], x2[:, 0]]))) == {0.0, 1.0}
    assert seg.report()["n_segments"] == 2 and seg.rate_hz == pytest.approx(500.0)


def test_gaps_of_columns_merge_and_short_segments_are_counted():
    t = np.arange(2000) * 0.002
    a = np.ones(2000)
    b = np.ones(2000)
    a[100:110] = np.nan                          # a hole right after the start (20 ms)
    b[1000:1003] = np.nan
    lg = _log(t, a=a, b=b)
    gaps = find_gaps(lg, ["a", "b"])
    assert [g.columns for g in gaps] == [("a",), ("b",)]
    seg = segment_log(lg, ["a", "b"], min_s=0.5)
    assert seg.short_dropped_s == pytest.approx(0.198)  # the 0.2 s before the early hole
    assert len(seg.segments) == 2


def test_merge_uses_the_densest_block_rate():
    t1 = np.arange(500) * 0.01                   # 100 Hz block
    t2 = np.arange(500) * 0.01 + 0.004           # another 100 Hz block, other instants
    m = merge_logs([_log(t1, a=t1), _log(t2, b=t2)])
    assert m.rate_hz == pytest.approx(100.0)    # not the 200 Hz of the union of stamps
    assert "densest block" in m.meta.extra["rate_note"]
    with pytest.raises(LogFormatError, match="do not overlap"):
        merge_logs([_log(t1, a=t1), _log(t1 + 100.0, b=t1)])


def test_stream_writer_round_trip_types_and_truncation(tmp_path):
    names = ("gyro.x", "pm.vbatMV", "pwm.m1_pwm", "rpm.m1")
    w = UsdStreamWriter(tmp_path / "a.bin", {"fixedFrequency": names})
    for k in range(100):
        w.record("fixedFrequency", 2000 * k, [0.5 * k, 3700.4, 70000.0 + k, -5.0])
    w.close()
    lg = read_log(tmp_path / "a.bin")
    assert lg.meta.extra["crc_ok"] and not lg.truncated
    assert lg.meta.extra["types"] == {"gyro.x": "f", "pm.vbatMV": "H", "pwm.m1_pwm": "I",
                                      "rpm.m1": "H"}
    assert lg["pm.vbatMV"][0] == 3700 and lg["rpm.m1"][0] == 0   # rounded, saturated
    assert lg["pwm.m1_pwm"][-1] == 70099 and lg.time[-1] == pytest.approx(0.198)
    w2 = UsdStreamWriter(tmp_path / "b.bin", {"fixedFrequency": names})
    w2.record("fixedFrequency", 0, [0, 0, 0, 0])
    w2.flush()                                   # never closed: a deck that lost power
    assert read_log(tmp_path / "b.bin").truncated


def test_config_txt_round_trip_and_bad_configs():
    cfg = PRESETS["brushed-cf21-rpm"]
    back = parse_config_txt(cfg.config_txt())
    assert (back.event, back.frequency_hz, back.mode, back.variables) == \
        ("fixedFrequency", 500.0, 1, cfg.variables)
    with pytest.raises(LogFormatError):
        parse_config_txt("2\n")
    with pytest.raises(ConfigError, match="unknown log variable"):
        UsdConfig(("nope.x",)).validate()
    with pytest.raises(ConfigError, match="mode"):
        UsdConfig(("gyro.x",), mode=5).validate()


def test_config_txt_layout_of_the_firmware_with_an_event_trigger():
    """usddeck.c: version, buffer, file name, enable, then on:EVENT blocks; fixedFrequency has
    frequency and mode lines, an event trigger (estPose) only its variables; '#' comments."""
    cfg = PRESETS["brushed-cf21-rpm"]
    rows = [r.split("#")[0].strip() for r in cfg.config_txt().splitlines()]
    k = rows.index("on:estPose")
    assert rows[:7] == ["1", "4096", "log", "1", "on:fixedFrequency", "500", "1"]
    assert tuple(rows[7:k]) == cfg.variables and tuple(rows[k + 1:]) == FN.LOC_SRV
    assert len(cfg.variables) <= 20
    text = ("1 # version\n512\nlog\n0\n# a comment line\non:estPose\nlocSrv.x\nlocSrv.qw\n"
            "on:fixedFrequency\n100\n2\ngyro.x\n")          # any order, as the deck reads it
    c = parse_config_txt(text)
    assert (c.event, c.frequency_hz, c.mode, c.variables) == ("fixedFrequency", 100.0, 2,
                                                               ("gyro.x",))
    assert c.triggers == (("estPose", ("locSrv.x", "locSrv.qw")),) and c.buffer_bytes == 512
    with pytest.raises(LogFormatError, match="one on:fixedFrequency"):
        parse_config_txt("1\n512\nlog\n0\non:estPose\nlocSrv.x\n")


def test_config_limits_of_the_deck_are_refused():
    many = FN.GYRO + FN.ACC_BODY + FN.RPM + FN.PWM + FN.LOC_SRV     # 21 > 20 per event
    with pytest.raises(ConfigError, match="at most 20"):
        UsdConfig(many).validate()
    with pytest.raises(ConfigError, match="known are"):
        UsdConfig(FN.GYRO, triggers=(("estNope", FN.LOC_SRV),)).validate()
    with pytest.raises(ConfigError, match="without variables"):
        UsdConfig(FN.GYRO, triggers=(("estPose", ()),)).validate()
    assert UsdConfig(FN.GYRO, triggers=(("estPose", FN.LOC_SRV),)).validate()


def test_event_ids_and_an_asynchronous_event(tmp_path):
    """Header ids: fixedFrequency 0xFFFF (FIXED_FREQUENCY_EVENT_ID), a trigger its own; the
    reader keeps both events, reports each one's rate and reads fixedFrequency by default."""
    import struct

    w = UsdStreamWriter(tmp_path / "p.bin", {"fixedFrequency": FN.GYRO, "estPose": FN.LOC_SRV})
    for k in range(200):
        w.record("fixedFrequency", 2000 * k, [1.0, 2.0, 3.0])
        if k % 5 == 0:                                             # 100 Hz mocap
            w.record("estPose", 2000 * k + 300, [0.1, 0.2, 0.3 + k, 0.0, 0.0, 0.0, 1.0])
    w.close()
    raw = (tmp_path / "p.bin").read_bytes()
    assert struct.unpack_from("<H", raw, 5)[0] == 0xFFFF
    lg = read_log(tmp_path / "p.bin")
    info = lg.meta.extra["usd_event_info"]
    assert lg.meta.extra["event"] == "fixedFrequency" and list(lg.columns) == list(FN.GYRO)
    assert info["estPose"]["records"] == 40 and info["estPose"]["rate_hz"] == pytest.approx(100)
    assert info["estPose"]["variables"] == list(FN.LOC_SRV)
    pose = read_log(tmp_path / "p.bin", event="estPose")
    assert pose["locSrv.z"][-1] == pytest.approx(195.3) and pose.time[0] == pytest.approx(3e-4)


def test_drop_model_rate_and_run_lengths():
    d = DropModel(per_min=4.0, run=(5, 7), rate_hz=500.0, seed=1)
    lost = sum(d.drop() for _ in range(500 * 600))   # 10 min of records
    runs = d.dropped_runs
    assert 25 <= len(runs) <= 60                      # 40 expected (Poisson)
    assert all(5 <= n <= 7 for _, n in runs) and lost == sum(n for _, n in runs)
