"""Artificial-horizon attitude indicator (QPainter, no pyqtgraph).

Angles are SI radians in the thesis' NED/FRD Euler convention (ZYX): roll > 0 right wing down,
pitch > 0 nose up, yaw > 0 clockwise seen from above. Convert firmware telemetry with
``cfindi.frames`` before calling :meth:`AttitudeIndicator.set_attitude`.
"""
from __future__ import annotations

import math

from PySide6 import QtCore, QtGui, QtWidgets

SKY = QtGui.QColor("#3b7dd8")
GROUND = QtGui.QColor("#8b5a2b")


class AttitudeIndicator(QtWidgets.QWidget):
    """Horizon that rolls and shifts with pitch; heading and numbers printed underneath."""

    #: Vertical pixels per degree of pitch, as a fraction of the widget's half height per 30 deg.
    PITCH_SPAN_DEG = 30.0

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.roll = 0.0
        self.pitch = 0.0
        self.yaw = 0.0
        self.setMinimumSize(160, 160)

    def set_attitude(self, roll: float, pitch: float, yaw: float) -> None:
        """Set roll, pitch, yaw [rad] (FRD/NED, see module docstring) and repaint."""
        vals = (roll, pitch, yaw)
        if not all(math.isfinite(v) for v in vals):
            return
        if vals != (self.roll, self.pitch, self.yaw):
            self.roll, self.pitch, self.yaw = vals
            self.update()

    def horizon_offset_px(self) -> float:
        """Horizon shift below the centre [px] for the current pitch (nose up -> horizon down)."""
        r = min(self.width(), self.height()) / 2.0
        return math.degrees(self.pitch) * r / self.PITCH_SPAN_DEG

    def paintEvent(self, event: QtGui.QPaintEvent) -> None:  # noqa: N802 - Qt API
        p = QtGui.QPainter(self)
        p.setRenderHint(QtGui.QPainter.RenderHint.Antialiasing)
        w, h = self.width(), self.height()
        r = min(w, h) / 2.0 - 4
        cx, cy = w / 2.0, h / 2.0
        clip = QtGui.QPainterPath()
        clip.addEllipse(QtCore.QPointF(cx, cy), r, r)
        p.setClipPath(clip)
        p.translate(cx, cy)
        # Positive roll (right wing down) turns the horizon anticlockwise on screen.
        p.rotate(-math.degrees(self.roll))
        off = self.horizon_offset_px()
        big = 4 * r
        p.fillRect(QtCore.QRectF(-big, -big + off, 2 * big, big), SKY)
        p.fillRect(QtCore.QRectF(-big, off, 2 * big, big), GROUND)
        p.setPen(QtGui.QPen(QtGui.QColor("white"), 2))
        p.drawLine(QtCore.QPointF(-big, off), QtCore.QPointF(big, off))
        p.setPen(QtGui.QPen(QtGui.QColor("white"), 1))
        for deg in (-20, -10, 10, 20):
            y = off - deg * r / self.PITCH_SPAN_DEG
            half = r * (0.25 if deg % 20 else 0.4)
            p.drawLine(QtCore.QPointF(-half, y), QtCore.QPointF(half, y))
        p.resetTransform()
        p.setClipping(False)
        # Fixed aircraft symbol.
        p.setPen(QtGui.QPen(QtGui.QColor("#ffcc00"), 4))
        p.drawLine(QtCore.QPointF(cx - r * 0.5, cy), QtCore.QPointF(cx - r * 0.15, cy))
        p.drawLine(QtCore.QPointF(cx + r * 0.15, cy), QtCore.QPointF(cx + r * 0.5, cy))
        p.drawEllipse(QtCore.QPointF(cx, cy), 3, 3)
        p.setPen(QtGui.QPen(QtGui.QColor("#222"), 2))
        p.drawEllipse(QtCore.QPointF(cx, cy), r, r)
        p.setPen(QtGui.QColor("white"))
        p.drawText(QtCore.QRectF(0, h - 22, w, 20), QtCore.Qt.AlignmentFlag.AlignCenter,
                   f"roll {math.degrees(self.roll):+5.1f}°  pitch {math.degrees(self.pitch):+5.1f}°"
                   f"  yaw {math.degrees(self.yaw):+6.1f}°")
        p.end()
