"""What every panel binds to: the store, the bridge, the task runner and the live session."""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cfindi.ui.bridge import LinkBridge
from cfindi.ui.tasks import TaskRunner
from cfindi.ui.viewmodels import TelemetryStore
from cfindi.ui.widgets.scrolling_plot import PlotRefresher


def default_out_dir(kind: str) -> Path:
    """Where the GUI writes ``kind`` files (``flights``, ``missions``, ``gui`` recordings):
    ``$CFINDI_OUT/kind``, else ``./out/kind`` (created when first written)."""
    return Path(os.environ.get("CFINDI_OUT") or Path.cwd() / "out") / kind


def fresh_path(folder: str | Path, prefix: str, suffix: str = "") -> Path:
    """``folder/prefix-YYYYmmdd-HHMMSS[-k]suffix`` that does not exist yet (never overwrites
    an earlier flight's file)."""
    base = Path(folder) / time.strftime(f"{prefix}-%Y%m%d-%H%M%S")
    path, k = Path(f"{base}{suffix}"), 2
    while path.exists():
        path, k = Path(f"{base}-{k}{suffix}"), k + 1
    return path


@dataclass
class AppContext:
    """Shared, explicitly passed GUI state (no singletons).

    ``session`` is the connected ``cfindi.ui.session.Session`` (or None); ``mock`` the embedded mock
    server handle when the GUI started one.
    """

    store: TelemetryStore
    bridge: LinkBridge
    tasks: TaskRunner
    refresher: PlotRefresher
    session: Any = None
    mock: Any = None
    extras: dict[str, Any] = field(default_factory=dict)

    def require_session(self) -> Any:
        """The connected session, or raise ``LinkError`` (shown to the user by the caller)."""
        from cfindi.errors import LinkError

        if self.session is None:
            raise LinkError("not connected: connect to a Crazyflie or start the embedded mock first")
        return self.session
