from tests.ui.conftest import connect
from PySide6 import QtCore
LEFT = QtCore.Qt.MouseButton.LeftButton
def test_fly_ident(qtbot, window, mock_cf, tmp_path):
    win = window
    connect(qtbot, win, mock_cf.uri)
    win.panels["RecordingPanel"].dir.setText(str(tmp_path))
    ip = win.panels["IdentPanel"]
    qtbot.mouseClick(ip.fly_btn, LEFT)
    try:
        qtbot.waitUntil(lambda: ip.path.text() != "", timeout=100000)
    finally:
        print("CONSOLE", win.console.plain_text()[-2500:], win.test_errors)
    with qtbot.waitSignal(ip.estimated, timeout=60000) as b2:
        qtbot.mouseClick(ip.run_btn, LEFT)
    print("ERRORS", b2.args[0]["errors"])
    print("SUMMARY", ip.summary.toPlainText())
