"""Fly a mission with the flight panel's mission box while the log-recording panel records.

Shared by the identification and disturbance panels: start recording -> run the mission ->
when it finishes, stop recording -> hand the saved log (and the mission report) back.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

from cfindi.ui.context import AppContext


def mission_and_recorder(ctx: AppContext, who: str) -> tuple[Any, Any] | None:
    """(mission box, recording panel), or None after reporting why a recorded flight cannot
    start (a panel missing, or a recording already running); ``who`` names the error source."""
    box = ctx.extras.get("mission_box")
    rec = ctx.extras.get("recording_panel")
    if box is None or rec is None:
        ctx.bridge.report_error(who, "the mission runner or the log recording panel is not "
                                "available")
        return None
    if rec.recorder is not None:
        ctx.bridge.report_error(who, "a recording is running: stop it first")
        return None
    return box, rec


def fly_while_recording(box: Any, rec: Any, mission: Path,
                        on_saved: Callable[[Any, Any], None],
                        on_finished: Callable[[Any], None] | None = None) -> None:
    """Record, fly ``mission``, stop recording; then ``on_saved(log path, mission report)``.

    ``on_finished(report)`` runs when the mission ends, before the recording is stopped. A
    mission the box refuses stops the recording again (``on_saved`` is then not called).
    """
    box.path.setText(str(mission))

    def finished(report: Any) -> None:
        box.finished.disconnect(finished)
        if on_finished is not None:
            on_finished(report)

        def saved(path: Any) -> None:
            rec.saved.disconnect(saved)
            on_saved(path, report)

        rec.saved.connect(saved)
        rec.stop_clicked()

    def started(_recorder: Any) -> None:
        rec.started.disconnect(started)
        box.finished.connect(finished)
        box.run_clicked()
        if box.run_btn.isEnabled():  # the mission was refused: stop recording again
            box.finished.disconnect(finished)
            rec.stop_clicked()

    rec.started.connect(started)
    rec.start_clicked()
