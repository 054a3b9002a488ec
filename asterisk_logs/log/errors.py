"""Errors of the log package."""

from __future__ import annotations

from asterisk_logs.errors import AsteriskError

__all__ = ["LogDamageError", "LogFormatError", "MissingAttachmentError"]


class LogFormatError(AsteriskError):
    """The file is not a readable asterisk-logs MCAP log."""


class LogDamageError(LogFormatError):
    """A log is damaged: a check failed or it was cut short (strict loading)."""


class MissingAttachmentError(LogFormatError, KeyError):
    """A log has no (intact) attachment of that name; also a KeyError for lookups."""

    def __str__(self) -> str:
        return Exception.__str__(self)
