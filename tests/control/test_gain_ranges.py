"""Offboard outer-loop gains: the documented safe ranges (derived on a linearised loop, checked
here), validation of edits (NaN, inf, out of range, bad text refused), and resolution of a set
name or an object."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from cfindi.control.gains import (OUTER_GAIN_RANGES, ThesisGains, check_outer_gains,
                                  describe_outer_gains, edit_outer_gains, load_gains,
                                  outer_gain_values, resolve_gains)
from cfindi.errors import ConfigError
from cfindi.fw.names import PARAM_BY_NAME

RANGE = {r.key: r for r in OUTER_GAIN_RANGES}


def margins(k_v: float, k_xi: float, tau: float = 0.015, ke: float | None = None,
            kw: float | None = None) -> tuple[float, float]:
    """(phase margin [deg], gain margin [dB]) of L(s) = K_v (s + K_xi) A(s) / s^2, A(s) the
    firmware INDI attitude loop (ref_err_p, ref_rate_p: firmware defaults unless given) with a
    delay ``tau`` [s]."""
    ke = PARAM_BY_NAME["ctrlINDI.ref_err_p"].default if ke is None else ke
    kw = PARAM_BY_NAME["ctrlINDI.ref_rate_p"].default if kw is None else kw
    w = np.logspace(-2, 3, 400000)
    s = 1j * w
    L = k_v * (s + k_xi) * ke * kw / (s ** 2 + kw * s + ke * kw) * np.exp(-s * tau) / s ** 2
    mag, ph = np.abs(L), np.unwrap(np.angle(L))
    i = int(np.argmin(np.abs(np.log(mag))))
    pm = 180.0 + math.degrees(ph[i])
    cross = np.where(np.diff(np.sign(ph + np.pi)))[0]
    gm = -20 * math.log10(mag[cross[0]]) if len(cross) else math.inf
    return pm, gm


def test_margin_model_limiting_case():
    """No delay, a very fast attitude loop: L -> K_v (s + K_xi) / s^2, whose phase margin is
    atan(w_c / K_xi) at the crossover |L(j w_c)| = 1 (analytic)."""
    k_v, k_xi = 2.0, 0.5
    wc = math.sqrt((k_v ** 2 + math.sqrt(k_v ** 4 + 4 * k_v ** 2 * k_xi ** 2)) / 2)
    ideal = math.degrees(math.atan(wc / k_xi))
    pm, gm = margins(k_v, k_xi, tau=0.0, ke=1e4, kw=1e4)
    assert pm == pytest.approx(ideal, abs=0.3) and gm > 40
    # the firmware attitude loop (poles ~7 and ~17 rad/s) costs about their phase at w_c
    pm_fw, _ = margins(k_v, k_xi, tau=0.0)
    lag = math.degrees(math.atan(wc / 7.1) + math.atan(wc / 16.9))
    assert pm_fw == pytest.approx(ideal - lag, abs=2.0)


def test_every_corner_of_the_safe_box_has_margins():
    kxi, kv = RANGE["k_xi.n"], RANGE["k_v.n"]
    for k_xi, k_v in itertools.product((kxi.lo, kxi.hi), (kv.lo, kv.hi)):
        if k_v < k_xi:
            continue  # refused by the damping rule (k_v >= k_xi)
        pm, gm = margins(k_v, k_xi)
        assert pm >= 15.0 and gm >= 6.0, (k_xi, k_v, pm, gm)
    pm, gm = margins(10.0, 3.0)  # well outside: the same model says unstable
    assert pm < 0 and gm < 0


def test_builtin_sets_are_inside_the_ranges():
    for name in ("thesis", "firmware_like"):
        g = check_outer_gains(load_gains(name))
        assert g.name == name
        assert len(outer_gain_values(g)) == len(OUTER_GAIN_RANGES) == 16


@pytest.mark.parametrize("key, value, match", [
    ("k_xi.n", float("nan"), "not a finite"),
    ("k_v.e", float("inf"), "not a finite"),
    ("k_v.d", 20.0, "outside the safe range"),
    ("max_tilt", 45.0, "outside the safe range"),   # degrees in the editor
    ("filter_wn", 5.0, "outside the safe range"),
    ("k_xi.e", "fast", "not a number"),
    ("k_eta.n", 1.0, "not an outer-loop gain"),
    ("k_xi.n", 1.5, "k_v.n = 1 < k_xi.n"),          # base k_v.n = 1: the damping rule
])
def test_bad_edits_are_refused(key, value, match):
    base = load_gains("firmware_like").with_(k_v=(1.0, 5.0, 5.0))
    with pytest.raises(ConfigError, match=match):
        edit_outer_gains(base, {key: value})


def test_edit_applies_in_si_and_names_the_change():
    base = load_gains("firmware_like")
    g = edit_outer_gains(base, {"k_xi.n": "1.2", "max_tilt": 15, "k_v.d": 4.0})
    assert g.k_xi == (1.2, 1.0, 1.0) and g.k_v == (5.0, 5.0, 4.0)
    assert g.max_tilt == pytest.approx(math.radians(15.0))
    assert base.k_xi == (1.0, 1.0, 1.0)  # frozen: the base set is unchanged
    assert g.name == "firmware_like (edited: k_xi.n, k_v.d, max_tilt)"
    assert "k_xi=1.2/1/1 1/s" in describe_outer_gains(g) and "max_tilt=15 deg" in describe_outer_gains(g)
    assert edit_outer_gains(base, {"k_xi.n": 1.0}).name == "firmware_like"  # nothing changed


def test_resolve_name_object_default():
    assert resolve_gains(None).name == "firmware_like"
    assert resolve_gains("thesis").k_xi == (0.7, 0.7, 0.7)
    g = edit_outer_gains(load_gains("thesis"), {"k_v.n": 2.0})
    assert resolve_gains(g) is g
    with pytest.raises(ConfigError, match="refused"):
        resolve_gains(load_gains("thesis").with_(k_v=(20.0, 1.5, 1.5)))
    with pytest.raises(ConfigError, match="unknown gain set"):
        resolve_gains("nope")
    with pytest.raises(ConfigError, match="ThesisGains"):
        resolve_gains(3.0)  # type: ignore[arg-type]
    with pytest.raises(ConfigError):  # the dataclass itself refuses NaN
        ThesisGains(k_xi=(math.nan, 1.0, 1.0))
