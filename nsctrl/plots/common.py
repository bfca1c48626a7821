"""What every figure module shares: the controllers' titles."""

from __future__ import annotations

#: Titles of the controllers of the chapter, by ``result.controller``.
CONTROLLER_TITLES = {"pid": "null-space PID", "nso": "null-space observer"}


def controller_title(result) -> str:
    """Readable name of the controller of ``result`` (the raw name if unknown)."""
    return CONTROLLER_TITLES.get(result.controller, str(result.controller))
