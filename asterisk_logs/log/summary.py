"""The footer and summary section of an MCAP file, read only when their CRC holds.

The summary repeats every schema and channel and indexes every chunk, attachment and metadata
record. The scan uses it to name channels whose own records were lost, to find the records
after a damaged one, and to check the message counts (its ``Statistics``).
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (
    AttachmentIndex,
    Channel,
    ChunkIndex,
    Footer,
    MetadataIndex,
    Schema,
    Statistics,
)

__all__ = ["FOOTER_SIZE", "MAGIC", "Summary", "read_footer", "read_summary"]

MAGIC = b"\x89MCAP0\r\n"
#: Opcode, length, summary start, summary offset start, summary CRC.
FOOTER_SIZE = 1 + 8 + 8 + 8 + 4
_HEAD = struct.Struct("<BQ")
_PARSE_ERRORS = (McapError, struct.error, ValueError, EOFError)


@dataclass
class Summary:
    """The records of a summary section whose CRC held."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    statistics: Statistics | None = None
    chunk_indexes: list[ChunkIndex] = field(default_factory=list)
    attachment_indexes: list[AttachmentIndex] = field(default_factory=list)
    metadata_indexes: list[MetadataIndex] = field(default_factory=list)

    def offsets(self) -> list[int]:
        """File offsets of the data-section records it indexes, sorted."""
        out = [c.chunk_start_offset for c in self.chunk_indexes]
        out += [a.offset for a in self.attachment_indexes]
        out += [m.offset for m in self.metadata_indexes]
        return sorted(set(out))


def read_footer(buf: bytes, at: int) -> Footer | None:
    """The footer record at ``at``, or None if it is not one."""
    if at < 0 or at + FOOTER_SIZE > len(buf):
        return None
    opcode, length = _HEAD.unpack_from(buf, at)
    if opcode != Opcode.FOOTER or length != FOOTER_SIZE - 9:
        return None
    start, offset_start, crc = struct.unpack_from("<QQI", buf, at + 9)
    return Footer(summary_start=start, summary_offset_start=offset_start, summary_crc=crc)


def summary_crc_ok(buf: bytes, footer: Footer, footer_at: int) -> bool | None:
    """Whether the footer's summary CRC holds (None: no CRC recorded)."""
    if footer.summary_crc == 0:
        return None
    start = footer.summary_start or footer_at
    if start > footer_at:
        return False
    return zlib.crc32(memoryview(buf)[start : footer_at + FOOTER_SIZE - 4]) == footer.summary_crc


def read_summary(buf: bytes) -> Summary | None:
    """The summary of a file that ends with an intact footer, summary CRC and magic; else None."""
    at = len(buf) - len(MAGIC) - FOOTER_SIZE
    if len(buf) < 2 * len(MAGIC) + FOOTER_SIZE or buf[-len(MAGIC) :] != MAGIC:
        return None
    footer = read_footer(buf, at)
    if footer is None or not footer.summary_start or not summary_crc_ok(buf, footer, at):
        return None
    out = Summary()
    stream = ReadDataStream(io.BytesIO(buf[footer.summary_start : at]))
    readers: dict[int, Callable[[ReadDataStream], object]] = {
        Opcode.SCHEMA: Schema.read,
        Opcode.CHANNEL: Channel.read,
        Opcode.STATISTICS: Statistics.read,
        Opcode.CHUNK_INDEX: ChunkIndex.read,
        Opcode.ATTACHMENT_INDEX: AttachmentIndex.read,
        Opcode.METADATA_INDEX: MetadataIndex.read,
    }
    try:
        while stream.count < at - footer.summary_start:
            opcode, length = stream.read1(), stream.read8()
            body = ReadDataStream(io.BytesIO(stream.read(length)))
            read = readers.get(opcode)
            if read is None:
                continue
            record = read(body)
            if isinstance(record, Schema):
                out.schemas[record.id] = record
            elif isinstance(record, Channel):
                out.channels[record.id] = record
            elif isinstance(record, Statistics):
                out.statistics = record
            elif isinstance(record, ChunkIndex):
                out.chunk_indexes.append(record)
            elif isinstance(record, AttachmentIndex):
                out.attachment_indexes.append(record)
            elif isinstance(record, MetadataIndex):
                out.metadata_indexes.append(record)
    except _PARSE_ERRORS:
        return None  # a CRC that holds over records that do not parse: a crafted file
    return out
