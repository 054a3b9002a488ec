"""Rescue a damaged or truncated log: rewrite everything readable as a clean, indexed file.

What is kept: every message the scan read (:mod:`asterisk_logs.log.scan`: chunks that pass their
CRC, the complete records of a chunk cut by the end of the file, messages whose channel record
precedes or follows them or comes only from the summary, messages of a channel id without any
record, on ``/recovered/channel_<id>``), every channel as a channel of its own, every metadata
record and every attachment. What could not be checked, or failed a check and is kept anyway,
is listed in the ``recovery`` metadata record (``failed``, ``unchecked``: JSON lists), and no
fresh CRC certifies bytes that failed theirs: an attachment whose CRC failed is stored with CRC
0 ("not available"). Chunks that fail their CRC are dropped (which message is damaged is
unknown) and counted as lost.

The file is written beside the output and moved into place only after it is read back with
every check passing, so a recovered file always reads.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.records import Channel

from asterisk_logs.log.errors import LogFormatError
from asterisk_logs.log.metadata import RECOVERY, recovery_marks
from asterisk_logs.log.read import scan
from asterisk_logs.log.scan import ChannelData, Scan
from asterisk_logs.log.writer import LogWriter

__all__ = ["Recovery", "recover"]


@dataclass
class Recovery:
    """What :func:`recover` kept, lost and marked."""

    source: Path
    out: Path
    damage: str | None
    messages: dict[str, int]
    #: Messages lost (None: some, how many is unknown).
    messages_lost: int | None
    failed: list[str] = field(default_factory=list)
    unchecked: list[str] = field(default_factory=list)
    first_ns: int = 0
    last_ns: int = 0

    @property
    def lost_anything(self) -> bool:
        """Messages were lost, or a record that failed its check was carried over."""
        return self.messages_lost != 0 or bool(self.failed)

    def report(self) -> dict[str, Any]:
        """The recovery as JSON-ready values."""
        return {
            "source": str(self.source),
            "out": str(self.out),
            "complete_input": self.damage is None,
            "damage": self.damage,
            "messages": self.messages,
            "messages_lost": self.messages_lost,
            "failed": self.failed,
            "unchecked": self.unchecked,
            "first_log_time_ns": self.first_ns,
            "last_log_time_ns": self.last_ns,
        }


def _channels(s: Scan) -> tuple[list[ChannelData], list[str]]:
    """The channels to write, the unknown ids on placeholder topics, and notes about them."""
    out = list(s.channels.values())
    notes = []
    for cid, data in s.unknown.items():
        topic = f"/recovered/channel_{cid}"
        data.channel = Channel(id=cid, topic=topic, message_encoding="", schema_id=0, metadata={})
        notes.append(
            f"{len(data.times)} messages of channel id {cid}, which had no channel "
            f"record, are on {topic} (no schema)"
        )
        out.append(data)
    return out, notes


def _marks(s: Scan, channels: list[ChannelData]) -> tuple[list[str], list[str]]:
    failed, unchecked = recovery_marks(s.metadata)
    names = sorted(n for n in s.metadata if n != RECOVERY)
    listed = f"metadata {', '.join(names)}"
    if s.metadata_suspect and names:
        failed.append(f"{listed}: the data-section CRC that covers them failed, nothing else did")
    elif s.data_crc == "failed" and names:
        unchecked.append(f"{listed}: the data-section CRC failed over other damage")
    elif s.data_crc == "missing" and names:
        unchecked.append(f"{listed}: the data-section CRC that covers them was not written")
    if "schema" not in s.metadata:
        failed.append("no 'schema' metadata record was readable (the log's version is unknown)")
    for a in s.bad_attachments:
        failed.append(f"attachment {a.name!r}: its CRC failed; stored without a CRC")
    for ch in channels:
        if ch.unchecked:
            unchecked.append(
                f"{ch.unchecked} messages of {ch.channel.topic!r} from a chunk cut by the end of "
                "the file (no CRC to check them)"
            )
    return failed, unchecked


def recover(src: str | Path, dst: str | Path) -> Recovery:
    """Rewrite ``src`` into ``dst`` (module docstring). Raises :class:`LogFormatError` when
    ``src`` holds no readable message (nothing is written then)."""
    src, dst = Path(src), Path(dst)
    s = scan(src)
    if s.message_count == 0:
        raise LogFormatError(
            f"{src}: no readable message ({s.damage or 'the log holds none'})",
            "there is nothing to recover; nothing was written",
        )
    channels, notes = _channels(s)
    failed, unchecked = _marks(s, channels)
    unchecked += notes
    tmp = dst.with_name(f".{dst.name}.recovering")
    try:
        first, last = _write(s, channels, tmp, failed, unchecked)
        _check(tmp, s.message_count)
        os.replace(tmp, dst)
    finally:
        tmp.unlink(missing_ok=True)
    return Recovery(
        source=src,
        out=dst,
        damage=s.damage,
        messages={f"{c.channel.topic}#{c.channel.id}": len(c.times) for c in channels},
        messages_lost=s.messages_lost,
        failed=failed,
        unchecked=unchecked,
        first_ns=first,
        last_ns=last,
    )


def _write(
    s: Scan, channels: list[ChannelData], out: Path, failed: list[str], unchecked: list[str]
) -> tuple[int, int]:
    """Write the file; returns the first and last log time [ns]."""
    with LogWriter(out, topics=()) as writer:
        ids = writer.copy_channels(channels)
        for name, meta in s.metadata.items():
            if name != RECOVERY:
                writer.add_metadata(name, meta)
        if failed or unchecked:
            writer.add_metadata(
                RECOVERY,
                {
                    "source": s.path.name,
                    "failed": json.dumps(failed),
                    "unchecked": json.dumps(unchecked),
                },
            )
        for a in s.attachments:
            writer.add_attachment(a.name, a.media_type, bytes(a.data), a.log_time)
        for a in s.bad_attachments:
            writer.add_attachment(a.name, a.media_type, bytes(a.data), a.log_time, crc=False)
        times = np.concatenate([ch.log_times() for ch in channels])
        owner = np.concatenate([np.full(len(ch.times), k) for k, ch in enumerate(channels)])
        slot = np.concatenate([np.arange(len(ch.times)) for ch in channels])
        payloads = [s.payloads(ch) for ch in channels]
        for i in np.argsort(times, kind="stable").tolist():
            k = int(owner[i])
            writer.write_channel(ids[k], int(times[i]), bytes(payloads[k][slot[i]]))
    return int(times.min()), int(times.max())


def _check(path: Path, messages: int) -> None:
    """Read the written file back: every check must pass and every message be there."""
    back = scan(path)
    if back.problems or back.message_count != messages:
        raise LogFormatError(
            f"the recovered file does not read back ({back.damage}; {back.message_count} of "
            f"{messages} messages)",
            "report this as a bug of asterisk recover",
        )
