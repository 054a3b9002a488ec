"""Read the records of an MCAP log once, tolerating damage: what the loader and tools build on.

The file is read sequentially with the mcap library's ``StreamReader`` (chunks emitted whole, CRCs
checked); each chunk is decompressed here and its message records are indexed by channel without
copying payloads (offsets into the chunk's bytes). A file that ends early (a killed recorder) or
holds a damaged chunk yields everything before the damage and a description of what was lost.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt
import zstandard
from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from asterisk_logs.errors import AsteriskError

__all__ = ["ChannelData", "LogFormatError", "Scan", "scan"]

_MESSAGE = 0x05
_SCHEMA = 0x03
_CHANNEL = 0x04
_RECORD_HEAD = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel, sequence, log_time, publish_time


class LogFormatError(AsteriskError):
    """The file is not a readable asterisk-logs MCAP log."""


@dataclass
class ChannelData:
    """One channel's messages: payloads as (chunk, offset, length), log times [ns]."""

    channel: Channel
    schema: Schema | None
    times: list[int] = field(default_factory=list)
    where: list[tuple[int, int, int]] = field(default_factory=list)

    def log_times(self) -> npt.NDArray[np.int64]:
        """Log times [ns] as an array."""
        return np.array(self.times, dtype=np.int64)


@dataclass
class Scan:
    """Everything read from a log."""

    path: Path
    size: int
    channels: dict[int, ChannelData] = field(default_factory=dict)
    schemas: dict[int, Schema] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: list[Attachment] = field(default_factory=list)
    chunks: list[bytes] = field(default_factory=list)
    complete: bool = False
    damage: str | None = None
    good_bytes: int = 0
    #: Chunks that could not be read (offset, reason); the scan goes on after them.
    bad_chunks: list[tuple[int, str]] = field(default_factory=list)

    def by_topic(self) -> dict[str, ChannelData]:
        """Channels by topic."""
        return {c.channel.topic: c for c in self.channels.values()}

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


def _decompress(chunk: Chunk) -> bytes:
    if chunk.compression == "zstd":
        data = zstandard.ZstdDecompressor().decompress(
            chunk.data, max_output_size=chunk.uncompressed_size
        )
    elif chunk.compression == "":
        data = bytes(chunk.data)
    elif chunk.compression == "lz4":
        import lz4.frame  # noqa: PLC0415 (optional, only for lz4 logs)

        data = lz4.frame.decompress(chunk.data)
    else:
        raise LogFormatError(f"unknown chunk compression {chunk.compression!r}", "")
    if len(data) != chunk.uncompressed_size:
        raise LogFormatError("chunk decompresses to the wrong size", "")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise LogFormatError("chunk CRC mismatch", "")
    return data


def _index_chunk(scan: Scan, data: bytes, topics: set[str] | None) -> None:
    """Index the message records of one decompressed chunk (schema/channel records too)."""
    k = len(scan.chunks)
    scan.chunks.append(data)
    pos = 0
    end = len(data)
    channels = scan.channels
    unpack_head = _RECORD_HEAD.unpack_from
    unpack_msg = _MESSAGE_HEAD.unpack_from
    while pos < end:
        if end - pos < 9:
            raise LogFormatError("chunk ends inside a record header", "")
        opcode, length = unpack_head(data, pos)
        body = pos + 9
        if body + length > end:
            raise LogFormatError("chunk ends inside a record", "")
        if opcode == _MESSAGE:
            channel_id, _, log_time, _ = unpack_msg(data, body)
            ch = channels.get(channel_id)
            if ch is not None:
                ch.times.append(log_time)
                ch.where.append((k, body + 22, length - 22))
        elif opcode in (_SCHEMA, _CHANNEL):
            _register(scan, data[body : body + length], opcode, topics)
        pos = body + length


def _register(scan: Scan, body: bytes, opcode: int, topics: set[str] | None) -> None:
    import io  # noqa: PLC0415

    from mcap.data_stream import ReadDataStream  # noqa: PLC0415

    stream = ReadDataStream(io.BytesIO(body))
    if opcode == _SCHEMA:
        schema = Schema.read(stream)
        scan.schemas[schema.id] = schema
    else:
        channel = Channel.read(stream)
        _add_channel(scan, channel, topics)


def _add_channel(scan: Scan, channel: Channel, topics: set[str] | None) -> None:
    if channel.id in scan.channels or (topics is not None and channel.topic not in topics):
        return
    scan.channels[channel.id] = ChannelData(channel, scan.schemas.get(channel.schema_id))


def scan(path: str | Path, topics: set[str] | None = None) -> Scan:
    """Read ``path`` (module docstring); ``topics`` limits which channels are indexed."""
    p = Path(path)
    try:
        size = p.stat().st_size
        f = open(p, "rb")  # noqa: SIM115 (closed below)
    except OSError as err:
        raise LogFormatError(f"cannot read {p}: {err.strerror}", "check the path") from err
    result = Scan(path=p, size=size)
    with f:
        head = f.read(8)
        if head[:5] != b"\x89MCAP":
            what = "empty" if not head else "not an MCAP file"
            raise LogFormatError(f"{p} is {what}", "give an MCAP log written by asterisk record")
        f.seek(0)
        reader = StreamReader(f, emit_chunks=True, validate_crcs=True, record_size_limit=size)
        try:
            for record in reader.records:
                _take(result, record, topics)
                result.good_bytes = f.tell()
        except (McapError, LogFormatError, zstandard.ZstdError, struct.error, ValueError) as err:
            result.damage = _describe(err)
        except EOFError as err:
            result.damage = f"the file ends early ({err})" if str(err) else "the file ends early"
    for ch in result.channels.values():
        if ch.schema is None:
            ch.schema = result.schemas.get(ch.channel.schema_id)
    if not result.complete and result.damage is None:
        result.damage = "the file ends before its footer"
    if result.bad_chunks:
        bad = ", ".join(f"at byte {o}: {why}" for o, why in result.bad_chunks[:3])
        more = f" and {len(result.bad_chunks) - 3} more" if len(result.bad_chunks) > 3 else ""
        skipped = f"{len(result.bad_chunks)} damaged chunk(s) skipped ({bad}{more})"
        result.damage = skipped if result.damage is None else f"{skipped}; {result.damage}"
    return result


def _take(result: Scan, record: object, topics: set[str] | None) -> None:
    """File one top-level record into the scan."""
    if isinstance(record, Chunk):
        try:
            data = _decompress(record)
        except (LogFormatError, zstandard.ZstdError, ValueError) as err:
            # A damaged chunk: skip it, the records after it are framed independently.
            result.bad_chunks.append((result.good_bytes, _describe(err)))
            return
        _index_chunk(result, data, topics)
    elif isinstance(record, Schema):
        result.schemas[record.id] = record
    elif isinstance(record, Channel):
        _add_channel(result, record, topics)
    elif isinstance(record, Metadata):
        result.metadata[record.name] = dict(record.metadata)
    elif isinstance(record, Attachment):
        result.attachments.append(record)
    elif isinstance(record, Message):
        ch = result.channels.get(record.channel_id)
        if ch is not None:
            result.chunks.append(bytes(record.data))
            ch.times.append(record.log_time)
            ch.where.append((len(result.chunks) - 1, 0, len(record.data)))
    elif isinstance(record, Footer):
        result.complete = True


def _describe(err: Exception) -> str:
    text = str(err).strip() or type(err).__name__
    truncated = isinstance(err, struct.error | EOFError) or "EndOfFile" in type(err).__name__
    if truncated:
        return "the file ends inside a record (truncated)"
    return f"damaged record ({text})"
