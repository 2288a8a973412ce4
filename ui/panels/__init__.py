"""Dockable panels of the main window. Each only binds widgets to `cfindi` logic via the context."""
