"""Errors of replay."""

from __future__ import annotations

from asterisk_logs.errors import AsteriskError

__all__ = ["ReplayError"]


class ReplayError(AsteriskError):
    """A log cannot be replayed (missing channels, bad controller)."""
