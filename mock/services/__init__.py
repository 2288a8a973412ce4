"""One module per CRTP port. Each exposes a class with ``port`` and ``handle(channel, data, out)``.

``out`` is a :class:`cfindi.mock.services.Reply` bound to the sender of the request: ``out(port, ch,
payload)`` answers it (from the bound socket); the server's reply object also has
``out.later(delay_s, port, ch, payload)``. Handlers validate lengths themselves and ignore
what the firmware ignores; they never raise on malformed input (the server also guards them).
"""
from __future__ import annotations

from collections.abc import Callable

#: ``out(port, channel, payload)``: send one packet to the client that sent the request.
Reply = Callable[[int, int, bytes], None]
