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
    assert "-n" in det  # the deterministic part on 2 workers
    assert _marker(rt) == "realtime" and rt[rt.index("--reruns") + 1] == "1"
    assert rt[rt.index("-n") + 1] == "2"
    assert "-rR" in det and "-rR" in rt  # reruns named in the summary


def test_explicit_marker_expression_is_one_invocation_as_given():
    (cmd,) = dev.test_commands(["-m", "not realtime", "tests/test_frames.py"])
    assert cmd[-3:] == ["-m", "not realtime", "tests/test_frames.py"] and "--reruns" not in cmd
    assert cmd[cmd.index("-n") + 1] == "2"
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
