"""Console panel: the vehicle's console text, link events and every error, time-stamped."""
from __future__ import annotations

import time

from PySide6 import QtGui, QtWidgets

from cfindi.ui.bridge import LinkBridge


class ConsolePanel(QtWidgets.QWidget):
    """Read-only text log; errors are shown in red and counted."""

    MAX_BLOCKS = 5000

    def __init__(self, bridge: LinkBridge, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.text = QtWidgets.QPlainTextEdit()
        self.text.setReadOnly(True)
        self.text.setMaximumBlockCount(self.MAX_BLOCKS)
        self.text.setFont(QtGui.QFontDatabase.systemFont(QtGui.QFontDatabase.SystemFont.FixedFont))
        clear = QtWidgets.QPushButton("Clear")
        clear.clicked.connect(self.text.clear)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(2, 2, 2, 2)
        lay.addWidget(self.text, 1)
        lay.addWidget(clear)
        self.errors: list[str] = []
        self._partial = ""
        bridge.console_text.connect(self.append_text)
        bridge.error.connect(self.append_error)

    def append_text(self, text: str) -> None:
        """Append console text (the firmware sends it in chunks; lines are completed here)."""
        self._partial += text
        *lines, self._partial = self._partial.split("\n")
        stamp = time.strftime("%H:%M:%S")
        for line in lines:
            self.text.appendPlainText(f"{stamp}  {line}")
        if len(self._partial) > 200:  # no newline coming: flush
            self.text.appendPlainText(f"{stamp}  {self._partial}")
            self._partial = ""

    def append_error(self, where: str, message: str) -> None:
        """Append an error line (red) and remember it."""
        self.errors.append(f"{where}: {message}")
        stamp = time.strftime("%H:%M:%S")
        esc = (message.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;"))
        self.text.appendHtml(f'<span style="color:#c00000">{stamp}  ERROR [{where}] {esc}</span>')

    def plain_text(self) -> str:
        """Everything shown (tests)."""
        return self.text.toPlainText()
