"""A lean MCAP writer: our message-record packing, the mcap library's records for the rest.

``mcap.writer.Writer.add_message`` costs about 8 µs per message in Python (a record object, a
``RecordBuilder``, per-message statistics); with six messages per tick that was half of the
recorder's cost and kept it under the 5x-faster-than-mcap-ros2-support target
(benchmarks/log_io.py). Here a message record is one ``struct.pack`` into the open chunk; chunks,
message indexes, metadata, attachments, the summary and the footer are the library's own record
classes (``mcap.records``) written with its ``RecordBuilder``, in the layout ``Writer.finish``
uses. The tests read every file back with the library's reader (CRCs validated), rosbags and
``rerun mcap check``.
"""

from __future__ import annotations

import struct
import zlib
from collections import defaultdict
from typing import BinaryIO

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

__all__ = ["ChunkWriter"]

MAGIC = b"\x89MCAP0\r\n"
_MESSAGE = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log, publish time
_MESSAGE_FIXED = 2 + 4 + 8 + 8


def _end(builder: RecordBuilder) -> bytes:
    data: bytes = builder.end()  # type: ignore[no-untyped-call]
    return data


class ChunkWriter:
    """Write an MCAP file: chunked, zstd, chunk, attachment, data-section and summary CRCs,
    every index."""

    def __init__(self, stream: BinaryIO, chunk_size: int = 1024 * 1024, level: int = 3) -> None:
        self._stream = stream
        self._chunk_size = chunk_size
        self._compressor = zstandard.ZstdCompressor(level=level)
        self._chunk = bytearray()
        self._chunk_start = 0
        self._chunk_end = 0
        self._chunk_messages = 0
        self._index: dict[int, list[tuple[int, int]]] = {}
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = defaultdict(int)
        self._first = 0
        self._last = 0
        self._messages = 0
        self._chunks = 0
        self._attachments = 0
        self._metadata = 0
        self._sequence = 0
        #: CRC-32 of every byte written so far: the data section's until DataEnd.
        self._crc = 0

    def _put(self, data: bytes) -> None:
        self._stream.write(data)
        self._crc = zlib.crc32(data, self._crc)

    # ------------------------------------------------------------ records
    def _write_record(self, record: object) -> tuple[int, int]:
        """Write one library record to the file; return (offset, length)."""
        builder = RecordBuilder()
        record.write(builder)  # type: ignore[attr-defined]
        data = _end(builder)
        offset = self._stream.tell()
        self._put(data)
        return offset, len(data)

    def _to_chunk(self, record: object) -> None:
        builder = RecordBuilder()
        record.write(builder)  # type: ignore[attr-defined]
        self._chunk += _end(builder)

    def start(self, profile: str, library: str) -> None:
        """Magic and header."""
        self._put(MAGIC)
        self._write_record(Header(profile=profile, library=library))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """A schema (also written into the open chunk, as the library does)."""
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas[schema.id] = schema
        self._to_chunk(schema)
        return schema.id

    def register_channel(
        self,
        topic: str,
        message_encoding: str,
        schema_id: int,
        metadata: dict[str, str] | None = None,
    ) -> int:
        """A channel (also written into the open chunk); ``schema_id`` 0: schemaless."""
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=dict(metadata or {}),
        )
        self._channels[channel.id] = channel
        self._to_chunk(channel)
        return channel.id

    def add_message(self, channel_id: int, log_time: int, data: bytes) -> None:
        """One message into the open chunk (publish time = log time)."""
        chunk = self._chunk
        if not self._chunk_messages:
            self._chunk_start = self._chunk_end = log_time
        elif log_time < self._chunk_start:
            self._chunk_start = log_time
        self._chunk_end = max(self._chunk_end, log_time)
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = []
        index.append((log_time, len(chunk)))
        chunk += _MESSAGE.pack(
            0x05, _MESSAGE_FIXED + len(data), channel_id, self._sequence, log_time, log_time
        )
        chunk += data
        self._sequence += 1
        self._chunk_messages += 1
        self._counts[channel_id] += 1
        if not self._messages:
            self._first = self._last = log_time
        elif log_time < self._first:
            self._first = log_time
        self._last = max(self._last, log_time)
        self._messages += 1
        if len(chunk) >= self._chunk_size:
            self.close_chunk()

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record (outside chunks, indexed)."""
        self.close_chunk()
        offset, length = self._write_record(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))
        self._metadata += 1

    def add_attachment(  # noqa: PLR0917 (the record's fields)
        self,
        create_time: int,
        log_time: int,
        name: str,
        media_type: str,
        data: bytes,
        crc: bool = True,
    ) -> None:
        """An attachment record (outside chunks, indexed); ``crc`` False stores CRC 0 ("not
        available"), for bytes whose own CRC failed: a fresh CRC would certify them."""
        self.close_chunk()
        record = Attachment(
            create_time=create_time, log_time=log_time, name=name, media_type=media_type, data=data
        )
        builder = RecordBuilder()
        record.write(builder)
        raw = _end(builder)
        if not crc:
            raw = raw[:-4] + bytes(4)
        offset, length = self._stream.tell(), len(raw)
        self._put(raw)
        self._attachment_indexes.append(
            AttachmentIndex(
                offset=offset,
                length=length,
                create_time=create_time,
                log_time=log_time,
                data_size=len(data),
                name=name,
                media_type=media_type,
            )
        )
        self._attachments += 1

    # ------------------------------------------------------------ chunks
    def close_chunk(self) -> None:
        """Compress and write the open chunk with its message indexes (nothing if empty)."""
        if not self._chunk:
            return
        raw = bytes(self._chunk)
        compressed = self._compressor.compress(raw)
        chunk = Chunk(
            message_start_time=self._chunk_start if self._chunk_messages else 0,
            message_end_time=self._chunk_end if self._chunk_messages else 0,
            uncompressed_size=len(raw),
            uncompressed_crc=zlib.crc32(raw),
            compression="zstd",
            data=compressed,
        )
        start, length = self._write_record(chunk)
        index_start = self._stream.tell()
        offsets = {}
        builder = RecordBuilder()
        for channel_id, records in self._index.items():
            offsets[channel_id] = index_start + builder.count
            MessageIndex(channel_id=channel_id, records=records).write(builder)
        index_data = _end(builder)
        self._put(index_data)
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=chunk.message_start_time,
                message_end_time=chunk.message_end_time,
                chunk_start_offset=start,
                chunk_length=length,
                message_index_offsets=offsets,
                message_index_length=len(index_data),
                compression="zstd",
                compressed_size=len(compressed),
                uncompressed_size=len(raw),
            )
        )
        self._chunks += 1
        self._chunk = bytearray()
        self._chunk_messages = 0
        self._index = {}

    def flush(self) -> None:
        """Close the open chunk and flush the stream (the caller fsyncs)."""
        self.close_chunk()
        self._stream.flush()

    # ------------------------------------------------------------ summary
    def finish(self) -> None:
        """Last chunk, data end, summary (schemas, channels, statistics, indexes, offsets),
        footer with the summary CRC, magic."""
        self.close_chunk()
        # The data section's CRC covers the magic and every record before DataEnd.
        self._write_record(DataEnd(data_section_crc=self._crc))
        summary_start = self._stream.tell()
        builder = RecordBuilder()
        offsets: list[SummaryOffset] = []
        stats = Statistics(
            message_count=self._messages,
            schema_count=len(self._schemas),
            channel_count=len(self._channels),
            attachment_count=self._attachments,
            metadata_count=self._metadata,
            chunk_count=self._chunks,
            message_start_time=self._first,
            message_end_time=self._last,
            channel_message_counts=dict(self._counts),
        )
        groups: list[tuple[Opcode, list[object]]] = [
            (Opcode.SCHEMA, list(self._schemas.values())),
            (Opcode.CHANNEL, list(self._channels.values())),
            (Opcode.STATISTICS, [stats]),
            (Opcode.CHUNK_INDEX, list(self._chunk_indexes)),
            (Opcode.ATTACHMENT_INDEX, list(self._attachment_indexes)),
            (Opcode.METADATA_INDEX, list(self._metadata_indexes)),
        ]
        for opcode, records in groups:
            group_start = builder.count
            for record in records:
                record.write(builder)  # type: ignore[attr-defined]
            offsets.append(
                SummaryOffset(
                    group_opcode=opcode,
                    group_start=summary_start + group_start,
                    group_length=builder.count - group_start,
                )
            )
        offset_start = summary_start + builder.count
        for offset in offsets:
            offset.write(builder)
        summary = _end(builder)
        crc = zlib.crc32(summary)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offset_start), crc)
        self._stream.write(summary)
        self._write_record(
            Footer(summary_start=summary_start, summary_offset_start=offset_start, summary_crc=crc)
        )
        self._stream.write(MAGIC)
