"""The fused simulator loop (engine="fused") against the per-tick loop (engine="loop"): the same
numbers, bit for bit, on the scenarios, batches, failures and the parallel kernel."""
from __future__ import annotations

import importlib

import numpy as np
import pytest

from cfindi.control.base import MODE_ATTITUDE, N_REF, R_MODE, R_ROLL, R_THRUST
from cfindi.dynamics.sensors import SensorConfig, counter_normals_batch
from cfindi.dynamics.state import hover_state
from cfindi.errors import ConfigError
from cfindi.params import load_vehicle
from cfindi.sim import ExitStatus, SimLimits, simulate
from cfindi.sim import _fused
from cfindi.sim import scenarios as sc
from cfindi.sim.scenarios import make_controller, run_scenario, step_reference

_sim_mod = importlib.import_module("cfindi.sim.simulate")
FIELDS = ("t", "x", "u", "rotor_cmd", "meas", "sf", "ref", "dist", "status", "status_time",
          "x_final")


def _same(a, b) -> None:
    assert a.info["engine"] == "loop" and b.info["engine"] == "fused"
    assert a.info["simulated_s"] == b.info["simulated_s"]
    for f in FIELDS:
        x, y = np.asarray(getattr(a, f)), np.asarray(getattr(b, f))
        assert x.shape == y.shape, f
        assert np.array_equal(x, y, equal_nan=True), f
    assert a.ctrl.keys() == b.ctrl.keys()
    for k in a.ctrl:
        assert np.array_equal(a.ctrl[k], b.ctrl[k], equal_nan=True), k


def _both(fn):
    return fn("loop"), fn("fused")


@pytest.mark.parametrize("name,vehicle,kw", [
    ("steps", "thesis", dict(duration=3.0)),                         # noisy, single vehicle
    ("disturbance", "cf21", dict(duration=3.0)),                     # time-varying disturbance
    ("hover", "cf21", dict(duration=1.0, sensors=SensorConfig.ideal(), wind=(1.0, 0.5, 0.0))),
    ("montecarlo", "thesis", dict(duration=1.5, n=21)),              # per-vehicle params, 3 blocks
])
def test_scenarios_bitwise_identical(monkeypatch, name, vehicle, kw):
    def run(engine):
        monkeypatch.setattr(sc, "simulate",
                            lambda *a, **k: _sim_mod.simulate(*a, engine=engine, **k))
        return run_scenario(name, load_vehicle(vehicle), "thesis", **kw).result
    a, b = _both(run)
    _same(a, b)
    assert b.overall_status == ExitStatus.COMPLETE


def test_attitude_mode_and_log_decimation_identical():
    v = load_vehicle("cf21")
    ref = np.zeros((300, N_REF))
    ref[:, R_MODE] = MODE_ATTITUDE
    ref[:, R_THRUST] = v.mass * v.gravity
    ref[100:, R_ROLL] = 0.1

    def run(engine):
        return simulate(make_controller("thesis", v), v, duration=0.6, reference=ref,
                        x0=hover_state(v, (0, 0, -1.0)), log_every=7, engine=engine,
                        sensors=SensorConfig.crazyflie(), seed=5)
    a, b = _both(run)
    _same(a, b)
    assert b.t[1] - b.t[0] == pytest.approx(7 / 500.0)
    assert b.euler[-1, 0] == pytest.approx(0.1, abs=0.02)  # follows the 0.1 rad roll command


@pytest.mark.parametrize("n", [1, 19])
def test_stop_on_failure_identical(n):
    """Every vehicle diverges (tight position limit): both loops stop after the same tick."""
    v = load_vehicle("thesis")

    def run(engine):
        return simulate(make_controller("thesis", v), v, duration=4.0,
                        reference=step_reference(((0.1, 1.0),)), batch=n,
                        x0=hover_state(v, (0, 0, -1.0)), limits=SimLimits(max_pos_error=0.5 + 0.0),
                        engine=engine, log_every=3)
    a, b = _both(run)
    _same(a, b)
    assert np.all(b.status == ExitStatus.DIVERGED)
    assert b.info["simulated_s"] < 1.0  # stopped at the divergence, not after 4 s


def test_parallel_kernel_identical(monkeypatch):
    v = load_vehicle("thesis")
    monkeypatch.setattr(_fused, "PARALLEL_THRESHOLD", 16)

    def run(engine):
        return simulate(make_controller("thesis", v), v, duration=0.3,
                        reference=step_reference(((0.0, 0.5),)), batch=40,
                        x0=hover_state(v, (0, 0, -1.0)), sensors=SensorConfig.crazyflie(),
                        seed=2, engine=engine)
    a, b = _both(run)
    _same(a, b)


def test_engine_errors():
    v = load_vehicle("cf21")
    with pytest.raises(ConfigError):
        simulate(make_controller("thesis", v), v, duration=0.1, engine="turbo")
    with pytest.raises(ConfigError, match="fused"):
        simulate(make_controller("firmware", v), v, duration=0.1, engine="fused")
    r = simulate(make_controller("firmware", v), v, duration=0.1)  # auto -> per-tick loop
    assert r.info["engine"] == "loop"


def test_per_vehicle_noise_does_not_depend_on_batch():
    """noise_ids: vehicle k's trajectory is the same alone, in a batch of 6, in any order."""
    v = load_vehicle("thesis")
    sens = SensorConfig.crazyflie()

    def run(ids):
        return simulate(make_controller("thesis", v), v, duration=0.5, batch=len(ids),
                        x0=hover_state(v, (0, 0, -1.0)), sensors=sens, seed=9,
                        noise_ids=np.array(ids), engine="fused")
    full = run([0, 1, 2, 3, 4, 5])
    part = run([4, 2])
    assert np.array_equal(part.x[:, 0], full.x[:, 4]) and np.array_equal(part.x[:, 1], full.x[:, 2])
    assert not np.array_equal(full.x[:, 0], full.x[:, 1])  # different vehicles, different noise
    gyro_err = full.meas[..., 10:13] - full.x[..., 10:13]
    assert np.std(gyro_err) == pytest.approx(sens.gyro_std, rel=0.1)
    with pytest.raises(ConfigError):
        simulate(make_controller("thesis", v), v, duration=0.1, sensors=sens, noise_ids=[0],
                 engine="loop")


def test_counter_normals_are_standard_normal():
    out = np.empty((20000, 19))
    counter_normals_batch(1, np.arange(20000, dtype=np.int64), 3, out)
    assert abs(out.mean()) < 0.01 and out.std() == pytest.approx(1.0, abs=0.01)
    assert abs(np.corrcoef(out[:, 0], out[:, 1])[0, 1]) < 0.03  # Box-Muller pair uncorrelated
    again = np.empty((2, 19))
    counter_normals_batch(1, np.array([7, 7], dtype=np.int64), 3, again)
    assert np.array_equal(again[0], out[7]) and np.array_equal(again[1], out[7])


def _py_uniform(seed: int, vid: int, stream: int, k: int) -> float:
    """The documented stream definition in plain Python (splitmix64 finaliser)."""
    m64, g = (1 << 64) - 1, 0x9E3779B97F4A7C15

    def mix(z: int) -> int:
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & m64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & m64
        return z ^ (z >> 31)
    h = mix((mix((seed * g + vid) & m64) + stream * g + k) & m64)
    return (h >> 11) / 2.0 ** 53


def test_counter_streams_follow_their_definition():
    import math

    from cfindi.dynamics.sensors import counter_normals, counter_uniform

    for args in ((0, 0, 0, 0), (1, 7, 3, 2), (123456, 999999, 41, 18)):
        assert counter_uniform(*args) == _py_uniform(*args)
    z = np.empty(19)
    counter_normals(5, 11, 3, z)
    u1, u2 = 1.0 - _py_uniform(5, 11, 7, 4), _py_uniform(5, 11, 8, 4)
    assert z[4] == pytest.approx(math.sqrt(-2 * math.log(u1)) * math.cos(2 * math.pi * u2), rel=1e-15)


def test_counter_normals_prefix_is_the_same_bits():
    # the fused loop draws only the first Z_ROTOR normals when there is no rotor sensor: they
    # must be exactly the full draw's, and the rotor draws must really be unused then
    from cfindi.dynamics.sensors import Z_ROTOR, counter_normals, counter_normals_n, measure1

    full, part = np.empty(19), np.full(19, -7.0)
    for vid, m in ((0, 0), (3, 17), (999_999, 5000)):
        counter_normals(9, vid, m, full)
        counter_normals_n(9, vid, m, part, Z_ROTOR)
        assert np.array_equal(part[:Z_ROTOR], full[:Z_ROTOR])
        assert np.all(part[Z_ROTOR + 1:] == -7.0)  # the last two pairs were not computed
    cfg = SensorConfig.crazyflie().vector()
    x = np.zeros(17)
    x[9], x[13:17] = 1.0, 2000.0
    o1, o2 = np.empty(21), np.empty(21)
    measure1(x, np.zeros(3), full, cfg, 3.7, o1)
    measure1(x, np.zeros(3), part, cfg, 3.7, o2)
    assert np.array_equal(o1, o2, equal_nan=True) and np.all(np.isnan(o1[16:20]))


def test_per_vehicle_references_identical():
    """Each of 10 vehicles gets its own position step: same numbers, and each reaches its own."""
    v = load_vehicle("thesis")
    n, ticks = 10, 1500
    ref = np.zeros((ticks, n, N_REF))
    ref[:, :, 2] = -1.0
    ref[100:, :, 0] = np.linspace(-0.5, 0.5, n)

    def run(engine):
        return simulate(make_controller("thesis", v), v, duration=3.0, reference=ref, batch=n,
                        x0=hover_state(v, (0, 0, -1.0)), engine=engine, log_every=10)
    a, b = _both(run)
    _same(a, b)
    assert np.allclose(b.x_final[:, 0], np.linspace(-0.5, 0.5, n), atol=0.02)


def test_prange_threads_wait_passively_unless_told_otherwise():
    # spinning OpenMP threads burned the CPU the working thread needed on the shared VM
    # (docs/core-plant-sim.md): the simulator asks libgomp for passive waiting by default, and
    # an explicit setting wins
    import os
    import subprocess
    import sys

    code = "import os, cfindi.sim; print(os.environ['OMP_WAIT_POLICY'])"
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=120, check=True).stdout.split()
    assert out[-1] == "PASSIVE"
    out = subprocess.run([sys.executable, "-c", code], env={**env, "OMP_WAIT_POLICY": "ACTIVE"},
                         capture_output=True, text=True, timeout=120, check=True).stdout.split()
    assert out[-1] == "ACTIVE"


def test_cos_sin_2pi_is_within_rounding_of_the_true_values():
    # the Box-Muller angle of the counter noise: exact reduction of u + fdlibm kernels; checked
    # against 80-bit long double cos/sin and against libm on the rounded 2 pi u (the formula it
    # replaced), over random 53-bit u, a regular grid and the quadrant boundaries
    from numba import njit

    from cfindi.dynamics.sensors import _cos_sin_2pi

    @njit
    def both(u, c, s):
        for i in range(u.shape[0]):
            c[i], s[i] = _cos_sin_2pi(u[i])

    rng = np.random.default_rng(3)
    u = np.concatenate([rng.integers(0, 2 ** 53, 200_000) * 2.0 ** -53,
                        np.arange(2 ** 14) * 2.0 ** -14, [1 - 2.0 ** -53, 2.0 ** -53]])
    c, s = np.empty_like(u), np.empty_like(u)
    both(u, c, s)
    two_pi = np.longdouble("6.28318530717958647692528676655900577")
    if np.finfo(np.longdouble).eps < 1e-18:  # x86 80-bit long double: a more precise reference
        ul = u.astype(np.longdouble) * two_pi
        assert np.max(np.abs(c - np.cos(ul))) < 2.5e-16
        assert np.max(np.abs(s - np.sin(ul))) < 2.5e-16
    assert np.max(np.abs(c - np.cos(2 * np.pi * u))) < 1e-15
    assert np.max(np.abs(s - np.sin(2 * np.pi * u))) < 1e-15
    assert np.max(np.abs(c * c + s * s - 1.0)) < 5e-16
    assert c[200_000] == 1.0 and s[200_000] == 0.0  # u = 0 (first grid point)
