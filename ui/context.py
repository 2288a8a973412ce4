"""What every panel binds to: the store, the bridge, the task runner and the live session."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ui.bridge import LinkBridge
from ui.tasks import TaskRunner
from ui.viewmodels import TelemetryStore
from ui.widgets.scrolling_plot import PlotRefresher


@dataclass
class AppContext:
    """Shared, explicitly passed GUI state (no singletons).

    ``session`` is the connected ``ui.session.Session`` (or None); ``mock`` the embedded mock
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
