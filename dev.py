#!/usr/bin/env python3
"""Bootstrap and run cfindi on a fresh machine that has only Python >= 3.10.

Usage:
    python3 dev.py demo [ARGS...]   # create .venv if needed, install, run `cfindi demo`
    python3 dev.py test [ARGS...]   # create .venv if needed, install, run the test suite:
                                    #   the deterministic part (-m "not realtime", 2 workers,
                                    #   never rerun), then the -m realtime set (2 workers, one
                                    #   rerun, reported); with -m EXPR only that selection
    python3 dev.py installed [--full] # build a wheel, install it (non-editable) into a fresh
                                    # venv next to PyPI's `mock`, run a test subset there
                                    # (--full: the demo and the whole suite)
    python3 dev.py run CMD [ARGS]   # run any command inside the virtual environment

The virtual environment lives in ``.venv`` next to this file. Dependencies are
(re)installed only when ``pyproject.toml`` changes (a hash stamp is kept in the venv).
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys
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


#: tests run against the installed wheel in CI (frames, CLI, the mock over real cflib and UDP);
#: `dev.py installed --full` runs the demo and the whole suite there instead
INSTALLED_TESTS = ["tests/test_frames.py", "tests/test_cli.py", "tests/mock/test_connect.py"]


def check_installed(rest: list[str]) -> int:
    """Test the package as a user installs it: ``pip wheel`` of this checkout, installed without
    ``-e`` into a fresh venv (its dependencies come from ``.venv`` through a .pth file, so nothing
    is downloaded twice) together with PyPI's ``mock``; then, from a folder holding only a copy
    of tests/ (the checkout is not on sys.path): both ``mock`` packages import, ``cfindi-mock``
    runs, and :data:`INSTALLED_TESTS` (or the tests named in ``rest``) pass. ``rest`` =
    ``["--full"]``: compile the kernels, run ``cfindi demo`` and the whole suite (2 workers)."""
    import shutil
    import tempfile

    full = rest == ["--full"]
    work = Path(tempfile.mkdtemp(prefix="cfindi-installed-"))
    try:
        fresh = work / "venv"
        venv.EnvBuilder(with_pip=True).create(fresh)
        fbin = fresh / BIN.name
        fpy = fbin / PY.name
        deps = subprocess.check_output(
            [str(PY), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], text=True)
        purelib = subprocess.check_output(
            [str(fpy), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], text=True)
        # appended after the fresh venv's own site-packages: the wheel and PyPI mock come first
        (Path(purelib.strip()) / "zz-cfindi-dev-deps.pth").write_text(deps.strip() + "\n")
        pip = [str(fpy), "-m", "pip", "install", "--disable-pip-version-check", "-q"]
        # built from a copy: setuptools leaves build/ and *.egg-info next to the sources
        src = work / "src"
        shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
            ".git", ".venv", "build", "dist", "out", "test-artifacts", "__pycache__", "*.egg-info"))
        subprocess.check_call([str(PY), "-m", "pip", "wheel", "--disable-pip-version-check",
                               "-q", "--no-deps", "-w", str(work / "dist"), str(src)])
        wheel = next((work / "dist").glob("cfindi-*.whl"))
        subprocess.check_call(pip + ["--no-deps", str(wheel), "mock"])
        shutil.copytree(ROOT / "tests", work / "tests",
                        ignore=shutil.ignore_patterns("__pycache__"))
        shutil.copy(ROOT / "pyproject.toml", work / "pyproject.toml")  # pytest settings only
        env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
        env.pop("PYTHONPATH", None)
        probe = ("import mock, cfindi, cfindi.mock, cfindi.ui, sys; "
                 "assert hasattr(mock, 'Mock') and hasattr(mock, 'patch'), mock.__file__; "
                 "assert 'cfindi-installed-' in cfindi.__file__, cfindi.__file__; "
                 "assert hasattr(cfindi.mock, 'MockCrazyflie'); "
                 "print('[dev] installed:', cfindi.__file__, '| PyPI mock:', mock.__file__)")
        pytest = [str(fpy), "-m", "pytest", "-q", "-rR", "-p", "no:cacheprovider"]
        # the two tests of the source tree itself (its layout and import graph) have no tree here
        tree_only = ["--ignore", "tests/test_architecture.py",
                     "--ignore", "tests/test_checkout_layout.py"]
        steps = [[str(fpy), "-c", probe],
                 [str(fbin / "cfindi-mock"), "--port", "0", "--duration", "0.5"]]
        if full:  # the kernels compile on first use in a fresh install (see `dev.py test`)
            # as `dev.py test`: the deterministic part never rerun, the realtime set once
            steps += [[str(fpy), "-m", "cfindi.warmup"], [str(fbin / "cfindi"), "demo"],
                      pytest + ["-n", "2", "-m", "not realtime", *tree_only, "tests"],
                      pytest + ["-n", "2", "-m", "realtime", "--reruns", "1", "tests"]]
        else:
            steps += [pytest + (rest or INSTALLED_TESTS)]
        for step in steps:
            print("[dev] installed:", " ".join(Path(step[0]).name if i == 0 else a
                                               for i, a in enumerate(step)), flush=True)
            rc = subprocess.call(step, cwd=work, env=env)
            if rc != 0:
                return rc
        return 0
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


def test_commands(args: list[str]) -> list[list[str]]:
    """The pytest invocations of ``dev.py test ARGS`` (see the module docstring)."""
    base = [str(PY), "-m", "pytest", "-q", "-rR"]
    expr = _marker_expr(args)
    if expr is not None:  # the user's selection, as given; reruns only for the realtime set,
        # and the deterministic part on 2 workers as in the full run
        extra = {"realtime": ["-n", "2", "--reruns", "1"],
                 "not realtime": ["-n", "2"]}.get(expr.strip(), [])
        return [base + extra + args]
    # both on 2 workers (the whole run must stay under 8 min on 2 cores; the realtime flights
    # mostly wait on wall time, and their limits allow for a neighbour worker)
    return [base + ["-n", "2", "-m", "not realtime", *args],
            base + ["-n", "2", "-m", "realtime", "--reruns", "1", *args]]


def run_tests(args: list[str], env: dict) -> int:
    """Run every invocation (all of them, even after a failure); exit code: the first nonzero
    one, where "no tests selected" (5) counts as success unless every invocation selected none."""
    codes = [subprocess.call(cmd, cwd=ROOT, env=env) for cmd in test_commands(args)]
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
    if cmd == "installed":
        return check_installed(rest)
    if cmd == "demo":
        args = [str(BIN / "cfindi"), "demo", *rest]
    elif cmd == "test":
        # compile every numba kernel into its on-disk cache first, so no test pays the compile
        # inside a timed link operation (see cfindi/warmup.py)
        rc = subprocess.call([str(PY), "-m", "cfindi.warmup"], cwd=ROOT, env=env)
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
