"""Exception hierarchy shared by every cfindi package (library code raises, never exits)."""
from __future__ import annotations


class CfindiError(Exception):
    """Base class of every error cfindi raises on purpose."""


class ConfigError(CfindiError):
    """A parameter, vehicle, gain or mission file is malformed or out of range."""


class LogFormatError(CfindiError):
    """A flight log is unreadable, truncated, or lacks the columns an estimator needs."""


class EstimationError(CfindiError):
    """An estimator cannot produce a trustworthy result (e.g. no excitation)."""


class LinkError(CfindiError):
    """The radio/UDP link failed, or the vehicle answered unexpectedly."""


class LinkTimeout(LinkError):
    """A link operation did not complete in time."""


class ParamError(LinkError):
    """A parameter is unknown, has the wrong type, or did not read back as written."""


class MissionAbort(CfindiError):
    """A mission stopped before completing (failsafe, criterion, user)."""
