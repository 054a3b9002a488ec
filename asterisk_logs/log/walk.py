"""Frame, parse and check the records of one file into a :class:`~asterisk_logs.log.scan.Scan`.

See :mod:`asterisk_logs.log.scan` for what is checked and kept. Records are parsed with the
mcap library's record classes; this module adds the framing that survives damage (resuming at
the next record the summary indexes or the next chunk header) and the CRCs the library's
readers skip (attachments, summary; the data section's only when DataEnd is reached).
"""

from __future__ import annotations

import io
import struct
import zlib
from collections import Counter

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    Channel,
    Chunk,
    DataEnd,
    Header,
    MessageIndex,
    Metadata,
    Schema,
)

from asterisk_logs.log.chunks import Budget, decompress
from asterisk_logs.log.errors import LogFormatError
from asterisk_logs.log.resolve import count_messages, resolve_channels
from asterisk_logs.log.scan import MAX_LOG_TIME_NS, ChannelData, Scan
from asterisk_logs.log.summary import (
    MAGIC,
    Summary,
    read_footer,
    read_summary,
    summary_crc_ok,
)

__all__ = ["Walker"]

_HEAD = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel, sequence, log_time, publish_time
_KNOWN = frozenset(int(o) for o in Opcode)
_SUMMARY_ONLY = frozenset(
    int(o)
    for o in (
        Opcode.CHUNK_INDEX,
        Opcode.ATTACHMENT_INDEX,
        Opcode.STATISTICS,
        Opcode.METADATA_INDEX,
        Opcode.SUMMARY_OFFSET,
    )
)
#: Records that belong in the data section only (read wherever they are found).
_DATA_ONLY = frozenset(
    int(o) for o in (Opcode.CHUNK, Opcode.MESSAGE, Opcode.ATTACHMENT, Opcode.METADATA)
)
_PARSE_ERRORS = (McapError, LogFormatError, struct.error, ValueError, EOFError, OverflowError)
#: Bytes of a zstd chunk record before its compression string: opcode, length, start and end
#: time, uncompressed size, CRC, the string's length (4, "zstd").
_ZSTD_MARK = b"\x04\x00\x00\x00zstd"
_ZSTD_AT = 1 + 8 + 8 + 8 + 8 + 4


def _name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.lower().replace("_", " ")
    except ValueError:
        return f"record 0x{opcode:02x}"


def _stream(body: bytes) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(body))


class Walker:
    """One pass over the bytes of a file (module docstring)."""

    def __init__(self, buf: bytes, result: Scan) -> None:
        self.buf = buf
        self.size = len(buf)
        self.out = result
        self.budget = Budget.for_file(self.size)
        self.summary: Summary | None = read_summary(buf)
        self.by_id: dict[int, ChannelData] = {}
        self.defined: dict[int, Channel] = {}
        self.early: Counter[int] = Counter()  # messages read before their channel record
        self.data_end = -1
        self.pending_loss = False  # a damaged chunk whose message indexes are not read yet
        self.pending_lost_known = False
        self.last_start = 7  # start of the last record framed (resyncs search after it)
        self.unknown_loss = False

    # ------------------------------------------------------------------ framing
    def run(self) -> None:
        """Read the file; raises :class:`LogFormatError` if it is not an MCAP file at all."""
        if not self._magic():
            return
        pos = 8
        while pos < self.size:
            nxt = self._step(pos)
            if nxt is None:
                break
            pos = nxt
        if not self.out.complete and self.out.cut is None:
            self.problem("the file ends before its footer, at a record boundary (none was cut)")
        self._resolve()

    def _magic(self) -> bool:
        """Check the leading magic; False if nothing follows it."""
        buf, path = self.buf, self.out.path
        if self.size == 0:
            raise LogFormatError(f"{path} is empty", "give an MCAP log")
        if self.size < 8 and MAGIC.startswith(buf):
            self.cut("the leading magic")
            return False
        if buf[:8] != MAGIC:
            if not self._plausible(8) or buf[8] != Opcode.HEADER:
                raise LogFormatError(
                    f"{path} is not an MCAP file", "give an MCAP log written by asterisk record"
                )
            self.problem("the file's leading magic is damaged")
        return True

    def _step(self, pos: int) -> int | None:
        """Read the record at ``pos``; the next record's offset, or None to stop."""
        if self.size - pos < 9:
            self.cut(f"a record header at byte {pos}")
            return None
        opcode, length = _HEAD.unpack_from(self.buf, pos)
        end: int = pos + 9 + length
        misplaced = (opcode == Opcode.FOOTER and end + 8 != self.size) or (
            opcode == Opcode.DATA_END and length != 4
        )
        if opcode not in _KNOWN or end > self.size or misplaced:
            return self._bad_frame(pos, opcode, length)
        prev, self.last_start = self.last_start, pos
        try:
            sound = self._record(opcode, pos, self.buf[pos + 9 : end])
        except _PARSE_ERRORS as err:
            self.problem(f"damaged {_name(opcode)} record at byte {pos} ({err})")
            if opcode in (Opcode.CHUNK, Opcode.MESSAGE):
                self.unknown_loss = True
            sound = False
        if not sound:
            # Its length may be damaged too: resume at the first record its span could hide.
            # Or the record before it was damaged, and its length hid a chunk's start.
            hidden = self._next_start(prev) if prev < pos else None
            if hidden is not None and (hidden >= pos or not self._spans(hidden, pos)):
                hidden = None
            found = [
                x
                for x in (end if self._plausible(end) else None, self._next_start(pos), hidden)
                if x is not None
            ]
            if not found:
                return None
            end = min(found)
        if not self.out.problems:
            self.out.good_bytes = end
        if opcode == Opcode.FOOTER:
            self._footer(pos, end)
            return None
        return end

    def _bad_frame(self, pos: int, opcode: int, length: int) -> int | None:
        """A record of an unknown opcode or a length beyond the file: resume after it, or end
        (a chunk cut by the end of the file yields what decodes)."""
        why = (
            f"unknown opcode 0x{opcode:02x}"
            if opcode not in _KNOWN
            else f"its length {length} runs past the end of the file"
        )
        # The previous record's length may be what is damaged: a record can hide in its span.
        nxt = self._next_start(self.last_start)
        if nxt is not None:
            self.problem(f"damaged record at byte {pos} ({why}); resumed at byte {nxt}")
            self.unknown_loss = True
            return nxt
        if opcode == Opcode.CHUNK:
            self._chunk(pos, self.buf[pos + 9 :], cut=True)
        if opcode in _KNOWN:
            self.cut(f"a {_name(opcode)} record at byte {pos}")
        else:
            self.problem(f"damaged record at byte {pos} ({why}); nothing after it")
            self.unknown_loss = True
        return None

    def problem(self, text: str) -> None:
        """Record a failed check."""
        self.out.problems.append(text)

    def cut(self, what: str) -> None:
        """The end of the file cut ``what``."""
        self.out.cut = what
        self.problem(f"the file ends inside {what} (truncated)")

    def _plausible(self, at: int) -> bool:
        """Whether a known record starts at ``at`` and fits in the file."""
        if at + 9 > self.size:
            return at == self.size
        opcode, length = _HEAD.unpack_from(self.buf, at)
        return opcode in _KNOWN and at + 9 + length <= self.size

    def _spans(self, start: int, pos: int) -> bool:
        """Whether the record at ``start`` runs past ``pos``."""
        return start + 9 + int(_HEAD.unpack_from(self.buf, start)[1]) > pos

    def _next_start(self, after: int) -> int | None:
        """The next record after a damaged one: indexed by the summary, or a chunk header."""
        found = [o for o in (self.summary.offsets() if self.summary else []) if o > after]
        at = after
        while (i := self.buf.find(_ZSTD_MARK, at + 1)) >= 0:
            start = i - _ZSTD_AT
            at = i
            if start > after and self.buf[start] == Opcode.CHUNK and self._plausible(start):
                found.append(start)
                break
        good = [o for o in found if self._plausible(o)]
        return min(good) if good else None

    # ------------------------------------------------------------------ records
    def _record(self, opcode: int, pos: int, body: bytes) -> bool:
        """Read one record; False if it failed a check (its framing is then in doubt)."""
        out = self.out
        if self._in_summary(opcode, pos):
            return True
        if opcode != Opcode.MESSAGE_INDEX:
            self._settle_loss()
        if opcode == Opcode.CHUNK:
            return self._chunk(pos, body)
        if opcode == Opcode.ATTACHMENT:
            return self._attachment(pos, body)
        if opcode == Opcode.MESSAGE_INDEX:
            index = MessageIndex.read(_stream(body))
            if self.pending_loss:
                out.messages_lost = (out.messages_lost or 0) + len(index.records)
                self.pending_lost_known = True
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            self._definition(opcode, body)
        elif opcode == Opcode.MESSAGE:
            self._message(body, len(out.chunks), 0, len(body))
            out.chunks.append(body)
        elif opcode == Opcode.METADATA:
            self._metadata(pos, body)
        elif opcode == Opcode.HEADER:
            Header.read(_stream(body))
        elif opcode == Opcode.DATA_END:
            self._data_end(pos, body)
        elif opcode in _SUMMARY_ONLY and self.data_end < 0:
            # No writer puts one there: the framing before it is in doubt (a damaged length
            # may have hidden a record's start, whose bytes then read as this one).
            self.problem(f"a summary record ({_name(opcode)}) in the data section at byte {pos}")
            return False
        return True

    def _in_summary(self, opcode: int, pos: int) -> bool:
        """Whether a record belongs to the summary section (read, CRC-checked, by
        :func:`read_summary`); a data record found there is read and reported."""
        if self.data_end < 0:
            return False
        if opcode in _DATA_ONLY:
            self.problem(f"a {_name(opcode)} record after the data end, at byte {pos}")
            return False
        return True

    def _metadata(self, pos: int, body: bytes) -> None:
        record = Metadata.read(_stream(body))
        if record.name in self.out.metadata:
            self.problem(f"a second metadata record {record.name!r} at byte {pos} (ignored)")
        else:
            self.out.metadata[record.name] = dict(record.metadata)

    def _settle_loss(self) -> None:
        if self.pending_loss and not self.pending_lost_known:
            self.unknown_loss = True
        self.pending_loss = False
        self.pending_lost_known = False

    def _attachment(self, pos: int, body: bytes) -> bool:
        stream = _stream(body)
        record = Attachment.read(stream)
        stored = struct.unpack_from("<I", body, stream.count - 4)[0]
        if stream.count != len(body):
            raise LogFormatError(f"{len(body) - stream.count} bytes beyond its fields", "")
        if stored and zlib.crc32(body[: stream.count - 4]) != stored:
            self.problem(f"attachment {record.name!r} at byte {pos} fails its CRC")
            self.out.bad_attachments.append(record)
            return False
        if not stored:
            self.out.notes.append(f"attachment {record.name!r} has no CRC (not checked)")
        self.out.attachments.append(record)
        return True

    def _data_end(self, pos: int, body: bytes) -> None:
        record = DataEnd.read(_stream(body))
        self.data_end = pos + 9 + len(body)
        if record.data_section_crc == 0:
            self.out.data_crc = "not recorded"
            self.out.notes.append("the data-section CRC is not recorded (metadata not checked)")
        elif zlib.crc32(memoryview(self.buf)[:pos]) == record.data_section_crc:
            self.out.data_crc = "ok"
        else:
            self.out.data_crc = "failed"
            if self.out.bad_chunks or self.out.bad_attachments or self.out.problems:
                self.problem("the data-section CRC fails (metadata cannot be checked)")
            else:
                self.out.metadata_suspect = True
                self.problem(
                    "the data-section CRC fails while every chunk and attachment passes its own: "
                    "a record without a CRC of its own (metadata, header, schema, channel or "
                    "message index) is damaged; which one is unknown"
                )

    def _footer(self, pos: int, end: int) -> None:
        footer = read_footer(self.buf, pos)
        if footer is None:
            self.problem(f"damaged footer at byte {pos}")
            return
        if self.data_end < 0:
            self.problem("the file has no data-end record")
        ok = summary_crc_ok(self.buf, footer, pos)
        expected = self.data_end if 0 <= self.data_end < pos else 0
        if ok is False or (footer.summary_start not in (0, expected)):
            self.problem("the summary CRC fails (the summary or footer is damaged)")
        elif ok is None:
            self.out.notes.append("the summary CRC is not recorded")
        tail = self.buf[end:]
        if tail[:8] != MAGIC:
            self.problem("the closing magic is damaged or missing")
        elif len(tail) > 8:
            self.problem(f"{len(tail) - 8} bytes follow the end of the log")
        self.out.complete = True

    # ------------------------------------------------------------------ chunks
    def _chunk(self, pos: int, body: bytes, cut: bool = False) -> bool:
        out = self.out
        try:
            stream = _stream(body)
            chunk = Chunk.read(stream)
            if not cut and stream.count != len(body):
                raise LogFormatError(f"{len(body) - stream.count} bytes beyond its fields", "")
            data = decompress(chunk, self.budget, cut=cut)
        except _PARSE_ERRORS as err:
            if cut:
                self.unknown_loss = True
                return False
            out.bad_chunks.append((pos, str(err)))
            self.problem(f"damaged chunk at byte {pos} ({err})")
            self.pending_loss = True
            return False
        k = len(out.chunks)
        out.chunks.append(data)
        complete = self._index(data, k, pos, cut)
        if cut and not (complete and len(data) == chunk.uncompressed_size):
            self.unknown_loss = True
        return complete

    def _index(self, data: bytes, k: int, pos: int, cut: bool) -> bool:
        """Index the records of one chunk; False if it ends inside a record."""
        at, end = 0, len(data)
        while at < end:
            if end - at < 9:
                break
            opcode, length = _HEAD.unpack_from(data, at)
            body = at + 9
            if body + length > end:
                break
            try:
                if opcode == Opcode.MESSAGE:
                    self._message(data, k, body, length, cut)
                elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
                    self._definition(opcode, data[body : body + length])
            except _PARSE_ERRORS as err:
                self.problem(f"chunk at byte {pos}: damaged record at offset {at} ({err})")
                self.unknown_loss = True
                return False
            at = body + length
        if at != end and not cut:
            self.problem(f"chunk at byte {pos} ends inside a record")
            self.unknown_loss = True
        return at == end

    def _message(self, data: bytes, k: int, body: int, length: int, cut: bool = False) -> None:
        if length < _MESSAGE_HEAD.size:
            raise LogFormatError(f"message record of {length} bytes", "")
        channel_id, _, log_time, _ = _MESSAGE_HEAD.unpack_from(data, body)
        if log_time > MAX_LOG_TIME_NS:
            self.out.rejected += 1
            return
        ch = self.by_id.get(channel_id)
        if ch is None:
            ch = self.by_id[channel_id] = ChannelData(
                Channel(id=channel_id, topic="", message_encoding="", schema_id=0, metadata={}),
                None,
            )
        if channel_id not in self.defined:
            self.early[channel_id] += 1
        ch.times.append(log_time)
        ch.where.append((k, body + _MESSAGE_HEAD.size, length - _MESSAGE_HEAD.size))
        if cut:
            ch.unchecked += 1

    def _definition(self, opcode: int, body: bytes) -> None:
        if opcode == Opcode.SCHEMA:
            schema = Schema.read(_stream(body))
            old = self.out.schemas.setdefault(schema.id, schema)
            if old != schema:
                self.problem(f"schema id {schema.id} is defined twice, differently")
            return
        channel = Channel.read(_stream(body))
        old_channel = self.defined.setdefault(channel.id, channel)
        if old_channel != channel:
            self.problem(f"channel id {channel.id} is defined twice, differently")

    # ------------------------------------------------------------------ channels
    def _resolve(self) -> None:
        """Channels from the data section, else the summary; counts against the statistics."""
        self._settle_loss()
        resolve_channels(self.out, self.summary, self.defined, self.by_id, self.early, self.problem)
        count_messages(self.out, self.summary, self.unknown_loss, self.problem)
