"""GUI test fixtures: a real mock over UDP on an ephemeral port and the real main window."""
from __future__ import annotations

import os

import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")


@pytest.fixture
def mock_cf(tmp_path, monkeypatch):
    """A running embedded mock (real-time, onboard INDI) on 127.0.0.1:<ephemeral>."""
    from cfindi.mock.instance import MockCrazyflie

    monkeypatch.setenv("CFINDI_CACHE", str(tmp_path / "cache"))
    m = MockCrazyflie(port=0, speed="realtime", controller=3, seed=1)
    try:
        yield m
    finally:
        m.stop()


@pytest.fixture
def window(request, qtbot, tmp_path, monkeypatch):
    """The main window, shown offscreen; closed (session and mock stopped) at teardown.

    A test's mock is set up first so that it is stopped only after the window has closed its
    link (a peer vanishing while cflib closes a link can deadlock cflib).
    """
    from cfindi.ui.main_window import MainWindow

    if "mock_cf" in request.fixturenames:
        request.getfixturevalue("mock_cf")
    monkeypatch.setenv("CFINDI_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CFINDI_OUT", str(tmp_path / "out"))  # flight logs, missions, recordings
    win = MainWindow()
    qtbot.addWidget(win)
    win.resize(1500, 950)
    win.show()
    errors: list[str] = []
    win.ctx.bridge.error.connect(lambda where, msg: errors.append(f"{where}: {msg}"))
    win.test_errors = errors  # type: ignore[attr-defined]
    yield win
    win.close()


def connect(qtbot, win, uri: str, timeout_ms: int = 30000):
    """Type ``uri`` in the connect bar, click Connect, wait for the session."""
    bar = win.connect_bar
    bar.uri.setCurrentText(uri)
    qtbot.mouseClick(bar.connect_btn, __import__("PySide6.QtCore", fromlist=["Qt"]).Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: win.ctx.session is not None or bool(win.test_errors), timeout=timeout_ms)
    assert win.ctx.session is not None, win.test_errors
    return win.ctx.session


def wait_for(qtbot, win, pred, timeout_ms: int, what: str) -> None:
    """``qtbot.waitUntil`` that, on timeout, says what the GUI showed (flight status, errors,
    the last console lines) instead of only that it timed out."""
    import pytestqt.exceptions

    try:
        qtbot.waitUntil(pred, timeout=timeout_ms)
    except pytestqt.exceptions.TimeoutError:
        fp = win.panels.get("FlightPanel")
        status = fp.status.text() if fp is not None else ""
        tail = win.console.plain_text().splitlines()[-8:]
        raise AssertionError(f"{what}: not within {timeout_ms} ms; flight status {status!r}; "
                             f"errors {win.test_errors}; console tail {tail}") from None
