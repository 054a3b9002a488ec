"""Crash-safe MCAP writer: chunked, zstd, CRCs; closes a chunk and fsyncs at least every
``flush_interval_s`` so that a SIGKILL loses at most that much.

The MCAP records are written by :class:`recorder.mcap_chunks.ChunkWriter` (our message packing,
the mcap library's record classes for chunks, indexes and summary: the library's ``Writer`` cost
too much per message for the recorder's speed target). Every flush closes the open chunk,
writes it out and ``os.fsync``s the file. A clean :meth:`close` writes the summary and index; a
killed process leaves a file whose complete chunks every MCAP reader streams (``asterisk
recover`` rewrites it with an index). (mcap ≥ 1.6's ``Writer`` has a public ``flush()`` too; the
FACTS.md note that it has none predates it.)
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import TracebackType
from typing import BinaryIO

from asterisk_logs import __version__
from asterisk_logs.errors import AsteriskError
from asterisk_logs.log import schema
from asterisk_logs.log.scan import ChannelData
from recorder.mcap_chunks import ChunkWriter

__all__ = ["DEFAULT_FLUSH_INTERVAL_S", "LogWriteError", "LogWriter"]

#: Default longest time between two chunk flushes [s] (issue 4).
DEFAULT_FLUSH_INTERVAL_S = 0.5
#: Chunks also close when they reach this many bytes uncompressed.
CHUNK_SIZE = 1024 * 1024


class LogWriteError(AsteriskError):
    """The log cannot be written (path, disk)."""


class LogWriter:
    """Write one log (module docstring). Use as a context manager or call :meth:`close`."""

    def __init__(
        self,
        path: str | Path,
        *,
        topics: tuple[str, ...] = tuple(schema.TOPICS),
        flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not flush_interval_s > 0:
            raise LogWriteError(
                f"flush interval {flush_interval_s} s", "give a positive flush interval"
            )
        self.path = Path(path)
        try:
            self._file: BinaryIO = open(self.path, "wb")  # noqa: SIM115 (closed in close())
        except OSError as err:
            raise LogWriteError(
                f"cannot write {self.path}: {err.strerror}", "check the directory and permissions"
            ) from err
        self._mcap = ChunkWriter(self._file, chunk_size=CHUNK_SIZE)
        self._mcap.start(profile="ros2", library=f"asterisk-logs {__version__}")
        self._schemas: dict[str, int] = {}
        self.channels: dict[str, int] = {}
        for topic in topics:
            self.add_channel(topic)
        self._clock = clock
        self._interval = flush_interval_s
        self._last_flush = clock()
        self._closed = False
        self.messages = 0

    # ------------------------------------------------------------ records
    def add_channel(
        self,
        topic: str,
        schema_name: str | None = None,
        schema_data: bytes | None = None,
        schema_encoding: str = "ros2msg",
        message_encoding: str = "cdr",
    ) -> int:
        """Register a channel: its schema from :data:`schema.TOPICS` and :data:`schema.MSGDEFS`
        unless given (``asterisk recover`` copies the schemas of the file it rescues)."""
        name = schema_name or schema.TOPICS[topic]
        if name not in self._schemas:
            data = schema_data if schema_data is not None else schema.MSGDEFS[name].encode()
            self._schemas[name] = self._mcap.register_schema(
                name=name, encoding=schema_encoding, data=data
            )
        channel = self._mcap.register_channel(
            topic=topic, message_encoding=message_encoding, schema_id=self._schemas[name]
        )
        self.channels[topic] = channel
        return channel

    def copy_channels(self, channels: Sequence[ChannelData]) -> None:
        """Register the channels of a scanned log, with their schemas, in their order."""
        for ch in channels:
            sch = ch.schema
            self.add_channel(
                ch.channel.topic,
                schema_name=sch.name if sch else "",
                schema_data=sch.data if sch else b"",
                schema_encoding=sch.encoding if sch else "",
                message_encoding=ch.channel.message_encoding,
            )

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record (string to string)."""
        self._mcap.add_metadata(name, data)

    def add_attachment(self, name: str, media_type: str, data: bytes, log_time_ns: int) -> None:
        """An attachment (the geometry file, the MJCF)."""
        self._mcap.add_attachment(
            create_time=time.time_ns(),
            log_time=log_time_ns,
            name=name,
            media_type=media_type,
            data=data,
        )

    def write(self, topic: str, log_time_ns: int, payload: bytes) -> None:
        """One message; flushes when the flush interval has passed."""
        self._mcap.add_message(self.channels[topic], log_time_ns, payload)
        self.messages += 1

    def tick_done(self) -> None:
        """Call once per control tick: flushes if the flush interval has passed."""
        if self._clock() - self._last_flush >= self._interval:
            self.flush()

    def flush(self) -> None:
        """Close the chunk in progress, write it and fsync the file."""
        self._mcap.flush()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._last_flush = self._clock()

    def close(self) -> None:
        """Finish the file: last chunk, summary, index, footer; fsync."""
        if self._closed:
            return
        self._closed = True
        self._mcap.finish()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
