"""Gap segmentation (cfindi.logs.segments) and the streaming micro-SD writer
(cfindi.logs.usdwriter): behaviour the estimators and the mock rely on."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.errors import ConfigError, LogFormatError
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


def test_drop_model_rate_and_run_lengths():
    d = DropModel(per_min=4.0, run=(5, 7), rate_hz=500.0, seed=1)
    lost = sum(d.drop() for _ in range(500 * 600))   # 10 min of records
    runs = d.dropped_runs
    assert 25 <= len(runs) <= 60                      # 40 expected (Poisson)
    assert all(5 <= n <= 7 for _, n in runs) and lost == sum(n for _, n in runs)
