"""The mock vehicle presets fly as their data says (real cflib over UDP)."""
from __future__ import annotations

import logging

import numpy as np
import pytest

from cfindi.logs import read_log
from cfindi.mission.runner import MissionRunner
from cfindi.mission.spec import mission_from_dict
from cfindi.mock import MockCrazyflie

logging.getLogger("cflib").setLevel(logging.CRITICAL)
MOTORS = ["motor.m1", "motor.m2", "motor.m3", "motor.m4"]


def _hover_pwm(vehicle: str, out) -> np.ndarray:
    mis = mission_from_dict({"mission": {"name": vehicle, "mode": "onboard", "log": MOTORS,
                                         "safety": {"stale_s": 0.45}},
                             "steps": [{"type": "arm"},
                                       {"type": "takeoff", "height": 0.4, "duration": 1.2,
                                        "hold": 2.0},
                                       {"type": "land", "duration": 1.2}]})
    from cfindi.clock import LockstepClock

    clk = LockstepClock()   # lockstep (docs/lockstep.md): faster than real time
    with MockCrazyflie(port=0, speed="lockstep", seed=7, vehicle=vehicle) as m:
        try:
            rep = MissionRunner(mis, uri=m.uri, out_dir=out, clock=clk).run()
        finally:
            clk.detach()
    assert rep.status == "completed", rep.reason
    log = read_log(rep.log)
    ev = next(e for e in log.events() if e.get("kind") == "step" and "land" in e.get("title", ""))
    cols = []
    for n in MOTORS:
        t, v = log.series(n)
        cols.append(v[(t > ev["t"] - 1.5) & (t < ev["t"])])   # the last 1.5 s of hover
    k = min(len(c) for c in cols)
    return np.array([c[:k].mean() for c in cols])


def test_weak_motor_needs_more_pwm_on_m4(tmp_path):
    """M4 gives 80 % of the thrust at equal PWM: in hover the controller drives it harder.
    Thrust ~ V^2..V^3 of the PWM, so 1/0.8 thrust needs about 8-12 % more PWM."""
    weak = _hover_pwm("weak_motor", tmp_path / "w")
    nominal = _hover_pwm("cf21", tmp_path / "n")
    r_weak = weak[3] / weak[:3].mean()
    r_nom = nominal[3] / nominal[:3].mean()
    assert r_nom == pytest.approx(1.0, abs=0.03)
    assert r_weak > r_nom + 0.06


def test_mock_usd_deck_logs_one_file_per_logging_session(tmp_path):
    """The mock's µSD deck (tune's stage 3 path): deck.bcUSD = 1, usd.logging 1 opens logNN on
    the card folder, 0 closes it with its CRC (a complete, strict-readable firmware file)."""
    import time

    from cfindi.fw import ident_names as FN
    from cfindi.link.vehicle import Vehicle
    from cfindi.logs.usdlog import read_usdlog
    from cfindi.mock import MockCrazyflie

    card = tmp_path / "card"
    with MockCrazyflie(port=0, speed="realtime", seed=1, usd_dir=str(card)) as m:
        v = Vehicle(m.uri)
        v.connect(10.0)
        try:
            assert int(v.params.get(FN.USD_DECK)) == 1 and int(v.params.get(FN.USD_LOGGING)) == 0
            assert not list(card.glob("log*"))          # nothing logged before it is enabled
            for n in range(2):
                v.params.set(FN.USD_LOGGING, 1)
                deadline = time.monotonic() + 10.0
                while m.read(lambda veh: veh.usd_deck.rec.writer.records) < 200:
                    assert time.monotonic() < deadline, "µSD deck recorded nothing"
                    time.sleep(0.05)
                v.params.set(FN.USD_LOGGING, 0)
        finally:
            v.close()
    files = sorted(p.name for p in card.glob("log*"))
    assert files == ["log00", "log01"]
    log = read_usdlog(card / "log01", strict=True)
    assert log.kind == "usdlog" and len(log.time) >= 200
    dt = float(np.median(np.diff(log.time)))
    assert dt == pytest.approx(0.002, rel=0.01)         # 500 Hz records
