"""Crash-safe MCAP writer: chunked, zstd, CRCs; closes a chunk and fsyncs at least every
``flush_interval_s`` of wall time so that a SIGKILL loses at most that much.

The MCAP records are written by :class:`~asterisk_logs.log.mcap_chunks.ChunkWriter` (our packing,
the mcap library's record classes for chunks, indexes and summary: the library's ``Writer`` cost
too much per message for the recorder's speed target). Every flush closes the open chunk,
writes it out and ``os.fsync``s the file. Flushes happen on time, not on ticks: a background
thread flushes when the interval has passed, so a controller stalled in a step still has every
message it produced on disk. A lock serialises the thread and the writer's callers. A clean
:meth:`close` writes the summary and index; a killed process leaves a file whose complete
chunks every MCAP reader streams (``asterisk recover`` rewrites it with an index).
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import TracebackType
from typing import BinaryIO

from asterisk_logs import __version__
from asterisk_logs.errors import AsteriskError
from asterisk_logs.log import schema
from asterisk_logs.log.mcap_chunks import ChunkWriter
from asterisk_logs.log.scan import ChannelData

__all__ = [
    "DEFAULT_FLUSH_INTERVAL_S",
    "MAX_FLUSH_INTERVAL_S",
    "MIN_FLUSH_INTERVAL_S",
    "OFFERED_QOS",
    "LogWriteError",
    "LogWriter",
    "check_flush_interval",
]

#: Channel metadata the ros2 MCAP profile requires (mcap docs/specification/profiles/ros2.md):
#: the publisher's QoS as rosbag2 writes it. Ours: reliable, volatile, keep all; no deadline,
#: lifespan or lease (the rmw "infinite" durations).
_INFINITE = "\n    sec: 2147483647\n    nsec: 4294967295"
OFFERED_QOS = (
    "- history: 2\n  depth: 0\n  reliability: 1\n  durability: 2\n"
    f"  deadline:{_INFINITE}\n  lifespan:{_INFINITE}\n  liveliness: 1\n"
    f"  liveliness_lease_duration:{_INFINITE}\n  avoid_ros_namespace_conventions: false"
)

#: Default longest time between two chunk flushes [s].
DEFAULT_FLUSH_INTERVAL_S = 0.5
#: Shortest flush interval [s]: an fsync per 10 ms is already a disk's worth of work.
MIN_FLUSH_INTERVAL_S = 0.01
#: Longest flush interval [s]: what a crash may lose; beyond a minute the bound means nothing.
MAX_FLUSH_INTERVAL_S = 60.0
#: Chunks also close when they reach this many bytes uncompressed.
CHUNK_SIZE = 1024 * 1024


class LogWriteError(AsteriskError):
    """The log cannot be written (path, disk)."""


def check_flush_interval(value: float) -> float:
    """``value`` [s] if it lies in the bounds, else :class:`LogWriteError`."""
    if not (math.isfinite(value) and MIN_FLUSH_INTERVAL_S <= value <= MAX_FLUSH_INTERVAL_S):
        raise LogWriteError(
            f"flush interval {value} s",
            f"give {MIN_FLUSH_INTERVAL_S}..{MAX_FLUSH_INTERVAL_S:.0f} s (what a crash may lose)",
        )
    return value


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
        check_flush_interval(flush_interval_s)
        self.path = Path(path)
        try:
            self._file: BinaryIO = open(self.path, "wb")  # noqa: SIM115 (closed in close())
        except OSError as err:
            raise LogWriteError(
                f"cannot write {self.path}: {err.strerror}", "check the directory and permissions"
            ) from err
        self._lock = threading.Lock()
        self._closed = False
        self._mcap = ChunkWriter(self._file, chunk_size=CHUNK_SIZE)
        self._mcap.start(profile="ros2", library=f"asterisk-logs {__version__}")
        self._schemas: dict[tuple[str, str, bytes], int] = {}
        #: Channel id by topic (the last one registered on a topic).
        self.channels: dict[str, int] = {}
        for topic in topics:
            self.add_channel(topic)
        self._clock = clock
        self._interval = flush_interval_s
        self._last_flush = clock()
        self.messages = 0
        self._done = threading.Event()
        self._flusher = threading.Thread(target=self._flush_on_time, daemon=True)
        self._flusher.start()

    def _flush_on_time(self) -> None:
        """Background thread: flush whenever the interval passed without a flush."""
        while not self._done.wait(self._interval / 4):
            with self._lock:
                if not self._closed and self._clock() - self._last_flush >= self._interval:
                    self._flush_locked()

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
        unless given (``asterisk recover`` copies the schemas of the file it rescues; an empty
        ``schema_name`` is a schemaless channel). Returns the channel id."""
        name = schema.TOPICS[topic] if schema_name is None else schema_name
        with self._lock:
            schema_id = 0  # schemaless
            if name:
                data = schema_data if schema_data is not None else schema.MSGDEFS[name].encode()
                key = (name, schema_encoding, data)
                if key not in self._schemas:
                    self._schemas[key] = self._mcap.register_schema(
                        name=name, encoding=schema_encoding, data=data
                    )
                schema_id = self._schemas[key]
            meta = {"offered_qos_profiles": OFFERED_QOS} if message_encoding == "cdr" else {}
            channel = self._mcap.register_channel(
                topic=topic, message_encoding=message_encoding, schema_id=schema_id, metadata=meta
            )
        self.channels[topic] = channel
        return channel

    def copy_channels(self, channels: Sequence[ChannelData]) -> list[int]:
        """Register the channels of a scanned log as they are (schema or none, metadata), in
        their order; returns the new ids (two channels on one topic stay two channels)."""
        ids = []
        with self._lock:
            for ch in channels:
                schema_id = 0  # schemaless
                sch = ch.schema
                if sch is not None:
                    key = (sch.name, sch.encoding, bytes(sch.data))
                    if key not in self._schemas:
                        self._schemas[key] = self._mcap.register_schema(*key)
                    schema_id = self._schemas[key]
                c = ch.channel
                ids.append(
                    self._mcap.register_channel(
                        c.topic, c.message_encoding, schema_id, dict(c.metadata)
                    )
                )
                self.channels[c.topic] = ids[-1]
        return ids

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record (string to string)."""
        with self._lock:
            self._mcap.add_metadata(name, data)

    def add_attachment(
        self, name: str, media_type: str, data: bytes, log_time_ns: int, crc: bool = True
    ) -> None:
        """An attachment (the geometry file, the MJCF); ``crc`` False stores CRC 0 (see
        :meth:`asterisk_logs.log.mcap_chunks.ChunkWriter.add_attachment`)."""
        with self._lock:
            self._mcap.add_attachment(
                create_time=time.time_ns(),
                log_time=log_time_ns,
                name=name,
                media_type=media_type,
                data=data,
                crc=crc,
            )

    def write(self, topic: str, log_time_ns: int, payload: bytes) -> None:
        """One message on the channel of ``topic``."""
        self.write_channel(self.channels[topic], log_time_ns, payload)

    def write_channel(self, channel_id: int, log_time_ns: int, payload: bytes) -> None:
        """One message on a channel given by id."""
        with self._lock:
            if self._closed:
                raise LogWriteError(f"{self.path} is already finished", "write before close()")
            self._mcap.add_message(channel_id, log_time_ns, payload)
            self.messages += 1

    def write_last(self, topic: str, log_time_ns: int, payload: bytes, timeout_s: float) -> bool:
        """One message from another thread than the writer's user (a watchdog): gives up
        (False) when the writer stays busy ``timeout_s``."""
        if not self._lock.acquire(timeout=timeout_s):
            return False
        try:
            if self._closed:
                return False
            self._mcap.add_message(self.channels[topic], log_time_ns, payload)
            self.messages += 1
        finally:
            self._lock.release()
        return True

    def tick_done(self) -> None:
        """Call once per control tick: flushes if the flush interval has passed."""
        if self._clock() - self._last_flush >= self._interval:
            self.flush()

    def flush(self) -> None:
        """Close the chunk in progress, write it and fsync the file."""
        with self._lock:
            if not self._closed:
                self._flush_locked()

    def _flush_locked(self) -> None:
        self._mcap.flush()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._last_flush = self._clock()

    def close(self, timeout_s: float = -1) -> bool:
        """Finish the file: last chunk, summary, index, footer; fsync. ``timeout_s``: give up
        (return False) when another thread holds the writer that long (-1: wait)."""
        if not self._lock.acquire(timeout=timeout_s):
            return False
        try:
            if self._closed:
                return True
            self._closed = True
            self._done.set()
            self._mcap.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
        finally:
            self._lock.release()
        return True

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
