"""Screenshot helpers for GUI tests: save under test-artifacts/ui and count coloured pixels."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6 import QtGui, QtWidgets

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts" / "ui"


def grab(widget: QtWidgets.QWidget, name: str) -> np.ndarray:
    """Render ``widget``, save ``test-artifacts/ui/<name>.png``, return an ``(h, w, 3)`` uint8 array."""
    QtWidgets.QApplication.processEvents()
    img = widget.grab().toImage().convertToFormat(QtGui.QImage.Format.Format_RGB888)
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    assert img.save(str(ARTIFACTS / f"{name}.png")), "screenshot not saved"
    w, h, bpl = img.width(), img.height(), img.bytesPerLine()
    buf = np.frombuffer(img.constBits(), dtype=np.uint8, count=h * bpl).reshape(h, bpl)
    return buf[:, : w * 3].reshape(h, w, 3).copy()


def color_mask(rgb: np.ndarray, color: str, tol: int = 40) -> np.ndarray:
    """Boolean mask of pixels within ``tol`` (per channel) of ``color`` ('#RRGGBB')."""
    c = QtGui.QColor(color)
    ref = np.array([c.red(), c.green(), c.blue()], dtype=int)
    return np.all(np.abs(rgb.astype(int) - ref) <= tol, axis=-1)


def widget_rect_in(parent: QtWidgets.QWidget, child: QtWidgets.QWidget) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) of ``child`` in ``parent`` pixel coordinates."""
    p = child.mapTo(parent, child.rect().topLeft())
    return p.x(), p.y(), p.x() + child.width(), p.y() + child.height()
