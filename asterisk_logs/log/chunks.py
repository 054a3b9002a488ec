"""Decompress MCAP chunks within a memory bound, whole or cut short.

A chunk declares its uncompressed size; a damaged or hostile one may declare 2^40 bytes. The
declared size is checked against the reader's budget (:class:`Budget`, a multiple of the file
size) before anything is allocated, and zstd is decoded as a stream that stops at the declared
size, so a frame that lies about its size cannot allocate more than that. A chunk cut by the end
of the file decodes as far as its bytes go: the caller keeps the complete records of that prefix
(they have no CRC to check).
"""

from __future__ import annotations

import io
import zlib
from dataclasses import dataclass

import zstandard
from mcap.records import Chunk

from asterisk_logs.log.errors import LogFormatError

__all__ = ["MAX_RATIO", "MEMORY_FLOOR", "Budget", "decompress"]

#: Uncompressed bytes allowed per byte of file: zstd gives our logs about 4x; 64x leaves room
#: for sparser data of other writers and stops decompression bombs.
MAX_RATIO = 64
#: Uncompressed bytes allowed for any file, however small [bytes].
MEMORY_FLOOR = 64 * 2**20
_READ = 2**20


@dataclass
class Budget:
    """Bytes the reader may still allocate for decompressed chunks."""

    left: int

    @classmethod
    def for_file(cls, size: int) -> Budget:
        """The budget for a file of ``size`` bytes."""
        return cls(MEMORY_FLOOR + MAX_RATIO * size)

    def take(self, n: int) -> None:
        """Reserve ``n`` bytes, or :class:`LogFormatError` if that is beyond the budget."""
        if n > self.left:
            raise LogFormatError(
                f"chunk declares {n} uncompressed bytes, beyond the reader's bound "
                f"({self.left} bytes left for this file)",
                "the length field is damaged",
            )
        self.left -= n


def _zstd(data: bytes, limit: int) -> tuple[bytes, bool]:
    """Decode at most ``limit`` bytes; (output, whether the stream decoded without error)."""
    reader = zstandard.ZstdDecompressor().stream_reader(io.BytesIO(data))
    out = bytearray()
    try:
        while len(out) <= limit:
            piece = reader.read(min(_READ, limit + 1 - len(out)))
            if not piece:
                break
            out += piece
    except zstandard.ZstdError:
        return bytes(out), False
    return bytes(out), True


def decompress(chunk: Chunk, budget: Budget, cut: bool = False) -> bytes:
    """The records of ``chunk``, CRC-checked; ``cut``: the chunk's bytes end early, return the
    prefix that decodes (unchecked). Raises :class:`LogFormatError` for a damaged chunk."""
    size = chunk.uncompressed_size
    budget.take(size)
    if chunk.compression == "zstd":
        data, clean = _zstd(chunk.data, size)
        if not clean and not cut:
            raise LogFormatError("chunk data does not decompress (zstd)", "")
    elif chunk.compression == "":
        data = bytes(chunk.data[:size])
    elif chunk.compression == "lz4":
        import lz4.frame  # noqa: PLC0415 (optional, only for lz4 logs)

        try:
            data = lz4.frame.LZ4FrameDecompressor().decompress(chunk.data, max_length=size + 1)
        except RuntimeError as err:
            if not cut:
                raise LogFormatError(f"chunk data does not decompress (lz4: {err})", "") from err
            data = b""
    else:
        raise LogFormatError(f"unknown chunk compression {chunk.compression!r}", "")
    if cut:
        budget.left += size - len(data[:size])
        return data[:size]
    if len(data) != size:
        raise LogFormatError(
            f"chunk decompresses to {len(data)} bytes, declares {size}", "the chunk is damaged"
        )
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise LogFormatError("chunk CRC mismatch", "the chunk's bytes are damaged")
    return data
