"""Read the records of an MCAP log once, checking everything, tolerating damage.

The file's top-level records are framed here, each parsed with the mcap library's record classes
(``mcap.records``), and every CRC that is present is checked: each chunk's, each attachment's,
the data section's (it covers the magic and every record before DataEnd, so also the metadata,
schema, channel and message-index records, which have none of their own) and the summary's.
Chunks decompress within a memory bound (:mod:`asterisk_logs.log.chunks`) and their message
records are indexed by channel without copying payloads (offsets into the chunk's bytes).

Damage never stops the scan silently: a record that does not parse or fails its CRC is skipped
and named in :attr:`Scan.problems`; the scan goes on at the next record, found by its length,
the summary's indexes or the next chunk's header. A chunk cut by the end of the file yields the
complete records its bytes decode to (counted in :attr:`ChannelData.unchecked`). Channels are
resolved once everything is read, so messages that precede their channel record are counted
(and reported), channels whose record was lost come from the summary, and messages of a channel
id that has no record anywhere are kept under that id (:attr:`Scan.unknown`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt
from mcap.records import Attachment, Channel, Schema

from asterisk_logs.log.errors import LogFormatError

__all__ = ["MAX_LOG_TIME_NS", "ChannelData", "LogFormatError", "Scan"]

#: Largest log time a reader keeps [ns]: int64, as every array of times here (292 years).
MAX_LOG_TIME_NS = 2**63 - 1


@dataclass
class ChannelData:
    """One channel's messages: payloads as (chunk, offset, length), log times [ns]."""

    channel: Channel
    schema: Schema | None
    times: list[int] = field(default_factory=list)
    where: list[tuple[int, int, int]] = field(default_factory=list)
    #: Messages decoded from a chunk cut by the end of the file (no CRC could check them).
    unchecked: int = 0

    def log_times(self) -> npt.NDArray[np.int64]:
        """Log times [ns] as an array."""
        return np.array(self.times, dtype=np.int64)


@dataclass
class Scan:
    """Everything read from a log, and every check that failed."""

    path: Path
    size: int
    channels: dict[int, ChannelData] = field(default_factory=dict)
    schemas: dict[int, Schema] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    #: Attachments whose CRC held (or that have none).
    attachments: list[Attachment] = field(default_factory=list)
    #: Attachments whose CRC failed (never in :attr:`attachments`).
    bad_attachments: list[Attachment] = field(default_factory=list)
    chunks: list[bytes] = field(default_factory=list)
    #: Footer, summary and closing magic read and checked: the file was finished.
    complete: bool = False
    #: Every failed check, in file order (empty: intact).
    problems: list[str] = field(default_factory=list)
    #: What was read but is not damage (a CRC not recorded, a channel named by the summary).
    notes: list[str] = field(default_factory=list)
    #: End of the last record read before the first problem [byte].
    good_bytes: int = 0
    #: Chunks that could not be read (offset, reason); the scan goes on after them.
    bad_chunks: list[tuple[int, str]] = field(default_factory=list)
    #: Messages of channel ids that have no channel record (a placeholder channel, topic "").
    unknown: dict[int, ChannelData] = field(default_factory=dict)
    #: Messages lost to the damage: a count, or None when some were lost but not how many.
    messages_lost: int | None = 0
    #: Messages read but refused (log time beyond :data:`MAX_LOG_TIME_NS`).
    rejected: int = 0
    #: The data-section CRC: "ok", "failed", "not recorded" (0) or "missing" (no DataEnd).
    data_crc: str = "missing"
    #: The data-section CRC failed and nothing else did: a record without a CRC of its own
    #: (metadata, header, schema, channel, message index) is damaged.
    metadata_suspect: bool = False
    #: The record the end of the file cut, e.g. "chunk at byte 1234" (None: none was cut).
    cut: str | None = None

    @property
    def damage(self) -> str | None:
        """The problems as one sentence, or None for an intact file."""
        return "; ".join(self.problems) if self.problems else None

    @property
    def message_count(self) -> int:
        """Messages read (channels and unknown channel ids)."""
        return sum(len(c.times) for c in (*self.channels.values(), *self.unknown.values()))

    def by_topic(self) -> dict[str, ChannelData]:
        """Channels by topic (the first channel of a topic that has several)."""
        out: dict[str, ChannelData] = {}
        for c in self.channels.values():
            out.setdefault(c.channel.topic, c)
        return out

    def payloads(
        self, data: ChannelData, index: npt.NDArray[np.int64] | None = None
    ) -> list[bytes]:
        """The payloads of a channel (all, or those at ``index``)."""
        chunks = self.chunks
        where = data.where if index is None else [data.where[i] for i in index]
        return [chunks[c][o : o + n] for c, o, n in where]

    def payload_bytes(self, data: ChannelData, index: npt.NDArray[np.int64] | None = None) -> bytes:
        """The payloads of a channel concatenated (for fixed-size messages)."""
        where = np.array(data.where, dtype=np.int64).reshape(-1, 3)
        if index is not None:
            where = where[index]
        sizes = np.unique(where[:, 2])
        if len(sizes) != 1:
            chunks = [memoryview(c) for c in self.chunks]
            return b"".join([chunks[c][o : o + n] for c, o, n in where.tolist()])
        # One size, and in each chunk the messages of a channel repeat at a constant stride (one
        # per tick, same neighbours): copy them as one strided view, not message by message.
        size = int(sizes[0])
        out = np.empty((len(where), size), dtype=np.uint8)
        for chunk in np.unique(where[:, 0]):
            rows = np.flatnonzero(where[:, 0] == chunk)
            offsets = where[rows, 1]
            buf = np.frombuffer(self.chunks[int(chunk)], dtype=np.uint8)
            steps = np.diff(offsets)
            if len(rows) > 1 and np.all(steps == steps[0]) and steps[0] >= size:
                view = np.lib.stride_tricks.as_strided(
                    buf[offsets[0] :], shape=(len(rows), size), strides=(int(steps[0]), 1)
                )
                out[rows] = view
            else:
                for r, o in zip(rows.tolist(), offsets.tolist(), strict=True):
                    out[r] = buf[o : o + size]
        return out.tobytes()
