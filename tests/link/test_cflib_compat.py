"""cflib_compat: the version check names what is unsupported; patches refuse a cflib without
the attribute they need."""
from __future__ import annotations

import logging

import pytest
from cflib.crazyflie import Crazyflie

from cfindi.errors import LinkError
from cfindi.link import cflib_compat


def test_installed_cflib_is_the_supported_release() -> None:
    assert cflib_compat.installed_cflib_version() == cflib_compat.SUPPORTED_CFLIB
    cflib_compat.check_cflib_version()  # does not raise


def test_other_release_is_refused_naming_each_patch() -> None:
    with pytest.raises(LinkError) as e:
        cflib_compat.check_cflib_version("0.1.35", unchecked=False)
    msg = str(e.value)
    assert "0.1.35" in msg and cflib_compat.SUPPORTED_CFLIB in msg
    for patch in cflib_compat.PATCHES:
        assert patch in msg


def test_unchecked_override_warns(caplog: pytest.LogCaptureFixture, monkeypatch) -> None:
    monkeypatch.setenv("CFINDI_CFLIB_UNCHECKED", "1")
    with caplog.at_level(logging.WARNING, logger=cflib_compat.__name__):
        cflib_compat.check_cflib_version("0.2.0")
    assert "0.2.0" in caplog.text and "not supported" in caplog.text


def test_missing_private_attribute_is_a_clear_error() -> None:
    class NoHandler:
        link = None

    with pytest.raises(LinkError, match="_link_error_cb"):
        cflib_compat.defer_link_errors(NoHandler())


def test_deferred_link_error_runs_handler_once_per_link_off_thread() -> None:
    import threading

    cf = Crazyflie(rw_cache=None)
    calls: list[tuple[str, str]] = []
    done = threading.Event()

    def handler(msg: str) -> None:
        calls.append((msg, threading.current_thread().name))
        done.set()

    cf._link_error_cb = handler  # noqa: SLF001 - the attribute the patch wraps
    cf.link = object()
    cflib_compat.defer_link_errors(cf)
    cf._link_error_cb("gone")  # noqa: SLF001
    cf._link_error_cb("gone again")  # same link: dropped
    assert done.wait(30.0)
    assert calls == [("gone", "cfindi-cflib-link-error")]


def test_silence_commander_sends_nothing() -> None:
    cf = Crazyflie(rw_cache=None)
    sent: list[object] = []
    cf.send_packet = sent.append  # the instance's own send: observe what the commander would send
    cf.commander.send_setpoint(0, 0, 0, 0)
    assert len(sent) == 1
    cflib_compat.silence_commander(cf)
    cf.commander.send_setpoint(0, 0, 0, 0)
    assert len(sent) == 1
