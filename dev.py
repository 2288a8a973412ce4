#!/usr/bin/env python3
"""Bootstrap and run cfindi on a fresh machine that has only Python >= 3.10.

Usage:
    python3 dev.py demo [ARGS...]   # create .venv if needed, install, run `cfindi demo`
    python3 dev.py test             # what CI runs (.ci/run): build a wheel, install it
                                    #   (non-editable) into a fresh venv next to PyPI's `mock`,
                                    #   check both import, warm the kernels there, then the
                                    #   whole suite on the installed package: the deterministic
                                    #   part (-m "not realtime", 3 workers, never rerun), the
                                    #   -m realtime set (3 workers, one rerun, reported; it runs
                                    #   the wheel's `cfindi demo`), and the source-tree tests
                                    #   (TREE_TESTS) on the checkout
    python3 dev.py test ARGS...     # quick iteration on the checkout: the pytest selection ARGS
                                    #   (-m "not realtime", -m realtime, files, -k ...)
    python3 dev.py installed ARGS.. # the pytest selection ARGS on the installed wheel instead
    python3 dev.py run CMD [ARGS]   # run any command inside the virtual environment

The virtual environment lives in ``.venv`` next to this file. Dependencies are
(re)installed only when ``pyproject.toml`` changes (a hash stamp is kept in the venv).
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import time
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PY = BIN / ("python.exe" if os.name == "nt" else "python")
STAMP = VENV / ".cfindi-install-stamp"


def _pyproject_hash() -> str:
    return hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()


def ensure_env() -> None:
    """Create the venv and install the project with its test extras when out of date."""
    if sys.version_info < (3, 10):
        sys.exit("cfindi needs Python >= 3.10 (found %s)" % sys.version.split()[0])
    if not PY.exists():
        print("[dev] creating virtual environment in .venv", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    want = _pyproject_hash()
    if STAMP.exists() and STAMP.read_text().strip() == want:
        return
    print("[dev] installing cfindi and its dependencies (first run only)", flush=True)
    pip = [str(PY), "-m", "pip", "install", "--disable-pip-version-check", "-q"]
    subprocess.check_call(pip + ["--upgrade", "pip"])
    subprocess.check_call(pip + ["-e", f"{ROOT}[test]"])
    STAMP.write_text(want)


#: tests of the source tree itself (its layout, its import graph, this script): they run against
#: the checkout; the rest of the suite runs against the installed wheel
TREE_TESTS = ["tests/test_architecture.py", "tests/test_checkout_layout.py", "tests/test_dev.py"]


def _phase(name: str, cmd: list[str], *, cwd: Path, env: dict) -> int:
    """Run one CI phase, print its wall time (the per-phase figures of the README)."""
    print(f"[dev] {name}: " + " ".join(Path(cmd[0]).name if i == 0 else a
                                       for i, a in enumerate(cmd)), flush=True)
    t0 = time.monotonic()
    rc = subprocess.call(cmd, cwd=cwd, env=env)
    print(f"[dev] {name}: exit {rc} after {time.monotonic() - t0:.1f} s", flush=True)
    return rc


def install_wheel(work: Path) -> Path:
    """``pip wheel`` of this checkout, installed without ``-e`` into a fresh venv in ``work``
    together with PyPI's ``mock`` (the fresh venv has no pip of its own: ``.venv``'s pip installs
    into it with ``--python``; the dependencies come from ``.venv`` through a .pth file placed
    after the venv's own site-packages, so nothing is downloaded twice and the wheel and PyPI
    ``mock`` come first). Returns the fresh venv's python."""
    import shutil

    fresh = work / "venv"
    venv.EnvBuilder(with_pip=False).create(fresh)
    fpy = fresh / BIN.name / PY.name
    paths = "import sysconfig; print(sysconfig.get_paths()['purelib'])"
    deps = subprocess.check_output([str(PY), "-c", paths], text=True).strip()
    purelib = subprocess.check_output([str(fpy), "-c", paths], text=True).strip()
    (Path(purelib) / "zz-cfindi-dev-deps.pth").write_text(deps + "\n")
    src = work / "src"  # built from a copy: setuptools leaves build/ and *.egg-info behind
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "dist", "out", "test-artifacts", "__pycache__", "*.egg-info"))
    pip = [str(PY), "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.check_call(pip + ["wheel", "--no-deps", "-w", str(work / "dist"), str(src)])
    wheel = next((work / "dist").glob("cfindi-*.whl"))
    subprocess.check_call(pip + ["--python", str(fpy), "install", "--no-deps", str(wheel), "mock"])
    shutil.rmtree(src)
    return fpy


#: both ``mock`` packages import side by side, cfindi from the wheel (not from the checkout)
PROBE = ("import mock, cfindi, cfindi.mock, cfindi.ui; "
         "assert hasattr(mock, 'Mock') and hasattr(mock, 'patch'), mock.__file__; "
         "assert 'cfindi-installed-' in cfindi.__file__, cfindi.__file__; "
         "assert hasattr(cfindi.mock, 'MockCrazyflie'); "
         "print('[dev] installed:', cfindi.__file__, '| PyPI mock:', mock.__file__)")


def warmup_commands(py: Path) -> list[list[str]]:
    """Compile every numba kernel family into its on-disk cache, in two processes (2 cores;
    each family's kernels live in their own modules, so the caches do not collide)."""
    from_ = "from cfindi.warmup import warm_up; print('[warmup]', warm_up(%r), flush=True)"
    return [[str(py), "-c", from_ % (fams,)] for fams in WARMUP_SPLIT]


#: the kernel families of cfindi/warmup.py, split in two halves of similar compile time
WARMUP_SPLIT = (("mock", "sim_batch"), ("offboard", "sim_thesis", "sim_firmware", "sim_fused"))


def warm_up(py: Path, *, cwd: Path, env: dict) -> int:
    t0 = time.monotonic()
    procs = [subprocess.Popen(c, cwd=cwd, env=env) for c in warmup_commands(py)]
    codes = [p.wait() for p in procs]
    print(f"[dev] warm-up: exit {max(codes)} after {time.monotonic() - t0:.1f} s", flush=True)
    return max(codes)


def run_installed(args: list[str], env: dict) -> int:
    """Test the package as a user installs it (:func:`install_wheel`), from a folder holding
    only a copy of tests/ (the checkout is not on sys.path): the import probe, ``cfindi-mock``,
    the kernel warm-up there, then ``args`` as pytest invocations (:func:`test_commands`; none:
    the whole suite: deterministic part, then the realtime set, whose demo test runs the wheel's
    ``cfindi demo``), plus :data:`TREE_TESTS` against the checkout. Exit code: the first failure."""
    import shutil
    import tempfile

    work = Path(tempfile.mkdtemp(prefix="cfindi-installed-"))
    try:
        t0 = time.monotonic()
        fpy = install_wheel(work)
        print(f"[dev] wheel built and installed: {time.monotonic() - t0:.1f} s", flush=True)
        shutil.copytree(ROOT / "tests", work / "tests", ignore=shutil.ignore_patterns(
            "__pycache__", *[Path(t).name for t in TREE_TESTS]))
        shutil.copytree(ROOT / "missions", work / "missions")  # example files the tests load
        shutil.copy(ROOT / "pyproject.toml", work / "pyproject.toml")  # pytest settings only
        fenv = dict(env)
        fenv.pop("PYTHONPATH", None)
        for name, cmd in (("probe", [str(fpy), "-c", PROBE]),
                          ("cfindi-mock", [str(fpy.parent / "cfindi-mock"), "--port", "0",
                                           "--duration", "0.5"])):
            if name == "cfindi-mock" and warm_up(fpy, cwd=work, env=fenv) != 0:
                return 1
            if _phase(name, cmd, cwd=work, env=fenv) != 0:
                return 1
        codes = []
        if not args:  # the source-tree tests, on the checkout's .venv
            codes.append(_phase("source tree", [str(PY), "-m", "pytest", "-q", *TREE_TESTS],
                                cwd=ROOT, env=env))
        for i, cmd in enumerate(test_commands(args, fpy)):
            # the slowest 20 of each phase in the CI log: where the time goes, run by run
            codes.append(_phase(f"installed pytest {i + 1}",
                                cmd + ["-p", "no:cacheprovider", "--durations=20"],
                                cwd=work, env=fenv))
        return _first_failure(codes)
    finally:
        shutil.rmtree(work, ignore_errors=True)


NO_TESTS = 5  #: pytest's exit code when the selection is empty


def _marker_expr(args: list[str]) -> str | None:
    """The ``-m`` expression among pytest ``args`` (None if there is none)."""
    for i, a in enumerate(args):
        if a == "-m" and i + 1 < len(args):
            return args[i + 1]
        if a.startswith("-m") and len(a) > 2:
            return a[2:]
    return None


#: xdist workers on this 2-core machine. Both parts mostly wait (lockstep handshakes over UDP,
#: real-time flights): on 2 workers the whole run used 39 % of the two cores (7:56 user +
#: 0:53 sys in 11:11). 4 workers ran the deterministic part at 179 % CPU (173 s instead of
#: 326 s) with the cores saturated; 3 keeps headroom for the flights that still pace on wall
#: time (whole fresh-clone runs 7:06-7:26 on 3, 6:41-6:48 on 4; README). The realtime set runs
#: on 3 as well (33 passed in 179 s at 120 % CPU); its limits allow for busy neighbours.
DET_WORKERS, RT_WORKERS = "3", "3"


def test_commands(args: list[str], py: Path = PY) -> list[list[str]]:
    """The pytest invocations of ``dev.py test ARGS`` with interpreter ``py`` (see the module
    docstring)."""
    base = [str(py), "-m", "pytest", "-q", "-rR"]
    expr = _marker_expr(args)
    if expr is not None:  # the user's selection, as given; reruns only for the realtime set,
        # and the deterministic part on as many workers as in the full run
        extra = {"realtime": ["-n", RT_WORKERS, "--reruns", "1"],
                 "not realtime": ["-n", DET_WORKERS]}.get(expr.strip(), [])
        return [base + extra + args]
    return [base + ["-n", DET_WORKERS, "-m", "not realtime", *args],
            base + ["-n", RT_WORKERS, "-m", "realtime", "--reruns", "1", *args]]


def run_tests(args: list[str], env: dict) -> int:
    """Run every invocation on the checkout (all of them, even after a failure)."""
    return _first_failure([subprocess.call(cmd, cwd=ROOT, env=env) for cmd in test_commands(args)])


def _first_failure(codes: list[int]) -> int:
    """The first nonzero exit code, where "no tests selected" (5) counts as success unless
    every invocation selected none."""
    real = [c for c in codes if c not in (0, NO_TESTS)]
    if real:
        return real[0]
    return NO_TESTS if all(c == NO_TESTS for c in codes) else 0


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in {"demo", "test", "run", "installed"}:
        print(__doc__)
        return 2
    ensure_env()
    env = dict(os.environ)
    env.setdefault("QT_QPA_PLATFORM", "offscreen")
    cmd, rest = argv[0], argv[1:]
    if cmd == "installed" or (cmd == "test" and not rest):
        return run_installed(rest, env)
    if cmd == "demo":
        args = [str(BIN / "cfindi"), "demo", *rest]
    elif cmd == "test":
        # compile every numba kernel into its on-disk cache first, so no test pays the compile
        # inside a timed link operation (see cfindi/warmup.py)
        rc = warm_up(PY, cwd=ROOT, env=env)
        if rc != 0:
            return rc
        return run_tests(rest, env)
    else:
        if not rest:
            print("usage: python3 dev.py run CMD [ARGS...]")
            return 2
        exe = BIN / rest[0]
        args = [str(exe) if exe.exists() else rest[0], *rest[1:]]
    return subprocess.call(args, cwd=ROOT, env=env)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
