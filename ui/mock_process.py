"""The GUI's embedded mock process: :class:`mock.process.MockProcess` (one implementation)."""
from mock.process import MockProcess

__all__ = ["MockProcess"]
