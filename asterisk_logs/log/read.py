"""Read a log file into a :class:`~asterisk_logs.log.scan.Scan`: every record framed, parsed and
checked (:mod:`asterisk_logs.log.walk`)."""

from __future__ import annotations

from pathlib import Path

from asterisk_logs.log.errors import LogFormatError
from asterisk_logs.log.scan import Scan
from asterisk_logs.log.walk import Walker

__all__ = ["scan"]


def scan(path: str | Path, topics: set[str] | None = None) -> Scan:
    """Read ``path`` (what is checked and kept: :mod:`asterisk_logs.log.scan`); ``topics``
    limits which channels are kept.

    Raises :class:`LogFormatError` for a file that cannot be read or is not an MCAP file.
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as err:
        raise LogFormatError(f"cannot read {p}: {err.strerror}", "check the path") from err
    result = Scan(path=p, size=len(data))
    Walker(data, result).run()
    if topics is not None:
        result.channels = {k: c for k, c in result.channels.items() if c.channel.topic in topics}
        result.unknown = {}
    return result
