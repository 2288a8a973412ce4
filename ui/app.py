"""`cfindi-gui` / `cfindi gui`: start the desktop ground station."""
from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence


def build_parser() -> argparse.ArgumentParser:
    """Options shared by `cfindi-gui` and `cfindi gui`."""
    p = argparse.ArgumentParser(prog="cfindi-gui", description="cfindi desktop ground station")
    add_arguments(p)
    return p


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the GUI options to ``p``."""
    p.add_argument("--uri", default="", help="connect to this URI at start (e.g. udp://127.0.0.1:19850)")
    p.add_argument("--mock", action="store_true", help="start the embedded mock and connect to it")
    p.add_argument("--fps", type=float, default=40.0, help="plot redraw rate [Hz] (default 40)")
    p.add_argument("--quit-after", type=float, default=0.0,
                   help="close after this many seconds (smoke tests; 0 = run until closed)")


def run(args: argparse.Namespace) -> int:
    """Create the application and the main window, run the event loop; returns the exit code."""
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY") \
            and sys.platform.startswith("linux"):
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    import pyqtgraph as pg
    from PySide6 import QtCore

    from cfindi.ui.main_window import MainWindow
    from cfindi.warmup import ensure_kernels

    ensure_kernels("gui")  # numba kernels ready before the window and any link (cold: a line)

    app = pg.mkQApp("cfindi")
    win = MainWindow(fps=args.fps)
    win.resize(1500, 950)
    win.show()
    bar = win.connect_bar
    if bar is not None:
        if args.mock:
            QtCore.QTimer.singleShot(0, lambda: bar.start_mock(connect=True))
        elif args.uri:
            bar.uri.setCurrentText(args.uri)
            QtCore.QTimer.singleShot(0, bar.connect_clicked)
    if args.quit_after > 0:
        QtCore.QTimer.singleShot(int(1000 * args.quit_after), win.close)
    return int(app.exec())


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `cfindi-gui` console script."""
    return run(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
