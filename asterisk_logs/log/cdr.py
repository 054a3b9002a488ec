"""Fixed-layout CDR (ROS 2, XCDR1 little endian) encoders and decoders for our channels.

A ROS 2 message whose strings never change (frame ids, joint names) and whose sequences always
have the same length has the same byte layout in every message. :class:`FixedLayout` plans that
layout once, from a list of fields, with the CDR alignment rules (each primitive aligned to its
size, counted from the end of the 4-byte encapsulation header); encoding a message is then one
``struct.pack`` and decoding a whole channel one ``numpy.frombuffer``. The independent CDR
implementations (rosbags, mcap-ros2-support) are the reference in the tests.

:class:`CdrWriter` is the plain, slow encoder for messages with changing strings (``/events``).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["ENCAPSULATION", "CdrWriter", "Field", "FixedLayout"]

#: CDR little endian, the encapsulation header of every ROS 2 message.
ENCAPSULATION = b"\x00\x01\x00\x00"

_SIZES = {"b": 1, "B": 1, "?": 1, "h": 2, "H": 2, "i": 4, "I": 4, "q": 8, "Q": 8, "d": 8, "f": 4}
_NUMPY = {"b": "i1", "B": "u1", "?": "?", "h": "<i2", "H": "<u2", "i": "<i4", "I": "<u4"}
_NUMPY |= {"q": "<i8", "Q": "<u8", "d": "<f8", "f": "<f4"}


def _string_bytes(value: str) -> bytes:
    data = value.encode("utf-8") + b"\x00"
    return struct.pack("<I", len(data)) + data


@dataclass(frozen=True)
class Field:
    """One field of a fixed layout.

    ``code``: a struct code ("d", "I", "i", "Q", "B", "?"...) with ``count`` values, or "const"
    for bytes that never change (``const``, e.g. an encoded string or a sequence length), which
    are aligned to ``align``. ``name`` names the variable fields (for decoding).
    """

    name: str
    code: str
    count: int = 1
    const: bytes = b""
    align: int = 1

    @staticmethod
    def string(value: str) -> Field:
        """A constant string (uint32 length, bytes, NUL)."""
        return Field("", "const", const=_string_bytes(value), align=4)

    @staticmethod
    def length(n: int) -> Field:
        """A constant sequence length (uint32)."""
        return Field("", "const", const=struct.pack("<I", n), align=4)


class FixedLayout:
    """A planned fixed CDR layout: encode with :meth:`encode`, decode many with :meth:`unpack`."""

    def __init__(self, fields: Sequence[Field]) -> None:
        offset = 0
        pieces: list[bytes | tuple[int, struct.Struct, str, int]] = []
        const_at: list[tuple[int, bytes]] = []
        names: list[str] = []
        formats: list[object] = []
        offsets: list[int] = []
        pending = bytearray()  # constant bytes (and padding) before the next variable field
        for f in fields:
            size = 1 if f.code == "const" else _SIZES[f.code]
            pad = (-offset) % (f.align if f.code == "const" else min(size, 8))
            pending += b"\x00" * pad
            offset += pad
            if f.code == "const":
                const_at.append((offset, f.const))
                pending += f.const
                offset += len(f.const)
                continue
            if pending:
                pieces.append(bytes(pending))
                pending.clear()
            dtype = _NUMPY[f.code]
            pieces.append((len(names), struct.Struct(f"<{f.count}{f.code}"), dtype, f.count))
            names.append(f.name)
            formats.append((dtype, (f.count,)) if f.count != 1 else dtype)
            offsets.append(4 + offset)
            offset += size * f.count
        if pending:
            pieces.append(bytes(pending))
        self.size = offset
        self._pieces = pieces
        self._consts = const_at
        self.names = tuple(names)
        self.dtype = np.dtype(
            {"names": names, "formats": formats, "offsets": offsets, "itemsize": 4 + offset}
        )

    @property
    def message_size(self) -> int:
        """Bytes of one encoded message, encapsulation header included."""
        return 4 + self.size

    def encode(self, *values: object) -> bytes:
        """One message from its variable fields in order.

        A field of count 1 takes a number; an array field a sequence of numbers, a numpy array
        (converted to the field's type) or little-endian ``bytes`` of the right length.
        """
        out = [ENCAPSULATION]
        for piece in self._pieces:
            if isinstance(piece, bytes):
                out.append(piece)
                continue
            index, packer, dtype, count = piece
            v = values[index]
            if isinstance(v, bytes):
                if len(v) != packer.size:
                    raise ValueError(f"{self.names[index]}: {len(v)} bytes, need {packer.size}")
                out.append(v)
            elif isinstance(v, np.ndarray):
                arr = np.ascontiguousarray(v, dtype=dtype).reshape(-1)
                if arr.size != count:
                    raise ValueError(f"{self.names[index]}: {arr.size} values, need {count}")
                out.append(arr.tobytes())
            elif count == 1:
                out.append(packer.pack(v))
            else:
                out.append(packer.pack(*v))  # type: ignore[misc]
        return b"".join(out)

    def offset(self, name: str) -> int:
        """Byte offset of a variable field in the encoded message (header included)."""
        fields = self.dtype.fields
        assert fields is not None
        return int(fields[name][1])

    def template(self) -> bytearray:
        """A message with the constants in place and zeros for the variable fields, for
        writers that fill fields in place (``struct.pack_into`` at :meth:`offset`)."""
        out = bytearray(ENCAPSULATION + bytes(self.size))
        for o, c in self._consts:
            out[4 + o : 4 + o + len(c)] = c
        return out

    def matches(self, payload: bytes) -> bool:
        """True if ``payload`` has this layout's size and constant bytes."""
        if len(payload) != self.message_size or payload[:4] != ENCAPSULATION:
            return False
        return all(payload[4 + o : 4 + o + len(c)] == c for o, c in self._consts)

    def unpack(self, payloads: Sequence[bytes]) -> npt.NDArray[np.void]:
        """Decode many messages of this layout into one structured array (fields by name)."""
        return np.frombuffer(b"".join(payloads), dtype=self.dtype)


class CdrWriter:
    """Plain CDR encoder (little endian) for messages with changing strings."""

    def __init__(self) -> None:
        self._buf = bytearray()

    def _align(self, n: int) -> None:
        self._buf += b"\x00" * ((-len(self._buf)) % n)

    def write(self, code: str, value: float | int | bool) -> CdrWriter:
        """Append one primitive."""
        size = _SIZES[code]
        self._align(min(size, 8))
        self._buf += struct.pack("<" + code, value)
        return self

    def string(self, value: str) -> CdrWriter:
        """Append a string."""
        self._align(4)
        self._buf += _string_bytes(value)
        return self

    def payload(self) -> bytes:
        """The encoded message with its encapsulation header."""
        return ENCAPSULATION + bytes(self._buf)
