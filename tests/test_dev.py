"""`dev.py test`: the deterministic part (never rerun) and the realtime set (one rerun) as two
pytest invocations; an explicit -m is run as given; pytest's "no tests" (5) is handled."""
from __future__ import annotations

import sys

import dev


def _marker(cmd: list[str]) -> str:
    """The pytest -m expression of a command (after ``python -m pytest``)."""
    return dev._marker_expr(cmd[cmd.index("pytest") + 1:])


def test_without_arguments_two_invocations_reruns_only_for_realtime():
    det, rt = dev.test_commands([])
    assert _marker(det) == "not realtime" and "--reruns" not in det
    assert "-n" in det  # the deterministic part on DET_WORKERS workers
    assert _marker(rt) == "realtime" and rt[rt.index("--reruns") + 1] == "1"
    assert rt[rt.index("-n") + 1] == dev.RT_WORKERS and det[det.index("-n") + 1] == dev.DET_WORKERS
    assert "-rR" in det and "-rR" in rt  # reruns named in the summary


def test_explicit_marker_expression_is_one_invocation_as_given():
    (cmd,) = dev.test_commands(["-m", "not realtime", "tests/test_frames.py"])
    assert cmd[-3:] == ["-m", "not realtime", "tests/test_frames.py"] and "--reruns" not in cmd
    assert cmd[cmd.index("-n") + 1] == dev.DET_WORKERS
    (cmd,) = dev.test_commands(["-m", "slow"])
    assert "--reruns" not in cmd and "-n" not in cmd
    (cmd,) = dev.test_commands(["-mrealtime"])
    assert "--reruns" in cmd
    a, b = dev.test_commands(["-k", "lockstep"])  # other arguments go to both invocations
    assert a[-2:] == ["-k", "lockstep"] and b[-2:] == ["-k", "lockstep"]


def test_exit_codes_no_tests_is_success_unless_nothing_ran_at_all(monkeypatch):
    def fake(codes):
        monkeypatch.setattr(dev, "test_commands", lambda args: [
            [sys.executable, "-c", f"raise SystemExit({c})"] for c in codes])
        return dev.run_tests([], {})

    assert fake([0, 5]) == 0 and fake([5, 0]) == 0 and fake([0, 0]) == 0
    assert fake([5, 5]) == 5
    assert fake([1, 0]) == 1 and fake([0, 1]) == 1 and fake([5, 2]) == 2


def test_no_arguments_tests_the_installed_wheel_a_selection_the_checkout(monkeypatch):
    calls = []
    monkeypatch.setattr(dev, "ensure_env", lambda: None)
    monkeypatch.setattr(dev, "run_installed", lambda args, env: calls.append(("wheel", args)) or 0)
    monkeypatch.setattr(dev, "warm_up", lambda py, cwd, env: 0)
    monkeypatch.setattr(dev, "run_tests", lambda args, env: calls.append(("tree", args)) or 0)
    assert dev.main(["test"]) == 0 and dev.main(["test", "-m", "not realtime"]) == 0
    assert dev.main(["installed", "tests/test_cli.py"]) == 0
    assert calls == [("wheel", []), ("tree", ["-m", "not realtime"]),
                     ("wheel", ["tests/test_cli.py"])]


def test_installed_run_uses_the_given_interpreter_and_the_tree_tests_exist():
    fresh = dev.ROOT / "elsewhere" / "python"
    assert all(cmd[0] == str(fresh) for cmd in dev.test_commands([], fresh))
    for t in dev.TREE_TESTS:
        assert (dev.ROOT / t).is_file(), t


def test_the_warmup_split_covers_every_kernel_family_once():
    from cfindi.warmup import FAMILIES

    names = [f for half in dev.WARMUP_SPLIT for f in half]
    assert sorted(names) == sorted(FAMILIES)
    assert len(dev.warmup_commands(dev.PY)) == 2
