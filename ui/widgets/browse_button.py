"""A push button that fills a line edit with a file chosen in an open-file dialog."""
from __future__ import annotations

from PySide6 import QtWidgets


def browse_button(parent: QtWidgets.QWidget, text: str, target: QtWidgets.QLineEdit, title: str,
                  directory: str, file_filter: str) -> QtWidgets.QPushButton:
    """Button ``text``; a click opens ``QFileDialog.getOpenFileName(parent, title, directory,
    file_filter)`` and writes the chosen path into ``target`` (cancel leaves it unchanged)."""
    btn = QtWidgets.QPushButton(text)

    def browse() -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(parent, title, directory, file_filter)
        if path:
            target.setText(path)

    btn.clicked.connect(browse)
    return btn
