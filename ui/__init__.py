"""cfindi desktop GUI (PySide6 + pyqtgraph). Views only: all logic lives in `cfindi`."""
