"""A seeded generator of damaged and hostile logs, for the fuzz tests of the log tools.

``mutants(base, n, seed)`` damages an intact log: truncations, bit flips inside every record
kind, zeroed, duplicated and deleted ranges, swapped records, lengths and declared sizes made
huge. ``crafted(dir)`` writes valid MCAP files with hostile content (timestamps, topics,
metadata, attachments, schemas). Every case carries the messages an intact chunk of the base
still holds (a lower bound on what recovery must keep).
"""

from __future__ import annotations

import random
import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from asterisk_logs.log import schema
from asterisk_logs.log.encode import event_payload, stamp
from asterisk_logs.log.mcap_chunks import ChunkWriter

_HEAD = struct.Struct("<BQ")


@dataclass(frozen=True)
class Record:
    """A top-level record of the base file."""

    opcode: int
    start: int
    end: int
    messages: int  # messages inside (chunks)


@dataclass(frozen=True)
class Case:
    """One file to run the tools on."""

    name: str
    data: bytes
    #: Messages of the base's chunks that appear intact in ``data``.
    intact_messages: int
    #: The file's bytes are the base's: every tool must exit 0.
    intact: bool


def records(data: bytes) -> list[Record]:
    """The top-level records of an intact file."""
    import io  # noqa: PLC0415

    from mcap.data_stream import ReadDataStream  # noqa: PLC0415
    from mcap.records import Chunk  # noqa: PLC0415

    from asterisk_logs.log.chunks import Budget, decompress  # noqa: PLC0415

    out = []
    pos = 8
    while pos < len(data) - 8:
        opcode, length = _HEAD.unpack_from(data, pos)
        end = pos + 9 + length
        n = 0
        if opcode == 0x06:
            chunk = Chunk.read(ReadDataStream(io.BytesIO(data[pos + 9 : end])))
            raw = decompress(chunk, Budget(1 << 30))
            at = 0
            while at < len(raw):
                op, ln = _HEAD.unpack_from(raw, at)
                n += op == 0x05
                at += 9 + ln
        out.append(Record(opcode, pos, end, n))
        pos = end
    return out


def _intact(data: bytes, recs: list[Record], base: bytes) -> int:
    return sum(r.messages for r in recs if r.messages and base[r.start : r.end] in data)


def _flip(rng: random.Random, data: bytes, lo: int, hi: int) -> bytes:
    b = bytearray(data)
    pos = rng.randrange(lo, hi)
    b[pos] ^= 1 << rng.randrange(8)
    return bytes(b)


def mutants(base: bytes, n: int, seed: int) -> Iterator[Case]:
    """``n`` damaged copies of ``base`` (module docstring), the same for the same seed."""
    rng = random.Random(seed)
    recs = records(base)
    kinds = sorted({r.opcode for r in recs})
    size = len(base)

    def truncate() -> tuple[str, bytes]:
        at = rng.randrange(0, size)
        return f"truncated at {at}", base[:at]

    def flip_record() -> tuple[str, bytes]:
        op = rng.choice(kinds)
        r = rng.choice([r for r in recs if r.opcode == op])
        return f"bit flip in record 0x{op:02x} at {r.start}", _flip(rng, base, r.start, r.end)

    def flip_anywhere() -> tuple[str, bytes]:
        return "bit flip", _flip(rng, base, 0, size)

    def zero() -> tuple[str, bytes]:
        a = rng.randrange(size)
        b = min(size, a + rng.choice((1, 8, 100, 4096)))
        return f"zeroed {a}..{b}", base[:a] + bytes(b - a) + base[b:]

    def duplicate() -> tuple[str, bytes]:
        a = rng.randrange(size)
        b = min(size, a + rng.choice((1, 9, 500, 5000)))
        return f"duplicated {a}..{b}", base[:b] + base[a:b] + base[b:]

    def delete() -> tuple[str, bytes]:
        a = rng.randrange(size)
        b = min(size, a + rng.choice((1, 9, 500, 5000)))
        return f"deleted {a}..{b}", base[:a] + base[b:]

    def swap() -> tuple[str, bytes]:
        i, j = sorted(rng.sample(range(len(recs)), 2))
        r, s = recs[i], recs[j]
        data = base[: r.start] + base[s.start : s.end] + base[r.end : s.start]
        return f"swapped records {i} and {j}", data + base[r.start : r.end] + base[s.end :]

    def huge_length() -> tuple[str, bytes]:
        r = rng.choice(recs)
        value = rng.choice((2**40, 2**64 - 1, size, r.end - r.start))
        b = bytearray(base)
        struct.pack_into("<Q", b, r.start + 1, value)
        return f"length {value} in record 0x{r.opcode:02x} at {r.start}", bytes(b)

    def huge_declared() -> tuple[str, bytes]:
        r = rng.choice([r for r in recs if r.opcode == 0x06])
        b = bytearray(base)
        struct.pack_into("<Q", b, r.start + 9 + 16, 2**40)  # the chunk's uncompressed size
        return f"chunk at {r.start} declares 2^40 bytes", bytes(b)

    makers: list[Callable[[], tuple[str, bytes]]] = [
        truncate,
        flip_record,
        flip_record,
        flip_anywhere,
        zero,
        duplicate,
        delete,
        swap,
        huge_length,
        huge_declared,
    ]
    for k in range(n):
        name, data = rng.choice(makers)()
        yield Case(f"{k}: {name}", data, _intact(data, recs, base), data == base)


def _writer_file(path: Path, build: Callable[[ChunkWriter], None]) -> None:
    with open(path, "wb") as f:
        w = ChunkWriter(f, chunk_size=4096)
        w.start(profile="ros2", library="fuzz")
        build(w)
        w.finish()


def _events_channel(w: ChunkWriter, topic: str = "/events") -> int:
    sid = w.register_schema(
        "rcl_interfaces/msg/Log", "ros2msg", schema.MSGDEFS["rcl_interfaces/msg/Log"].encode()
    )
    return w.register_channel(topic, "cdr", sid)


def _meta(w: ChunkWriter, **run: str) -> None:
    w.add_metadata("schema", {"version": schema.SCHEMA_VERSION, "name": "asterisk-logs"})
    if run:
        w.add_metadata("run", dict(run))


def _events(w: ChunkWriter, cid: int, times: list[int]) -> None:
    for t in times:
        w.add_message(cid, t, event_payload(t % 10**9, 20, f"event at {t}"))


def crafted(out: Path) -> list[tuple[str, Path]]:  # noqa: PLR0915 (one case per block)
    """Valid MCAP files with hostile content, written into ``out``."""
    cases: dict[str, Callable[[ChunkWriter], None]] = {}

    def case(name: str) -> Callable[[Callable[[ChunkWriter], None]], None]:
        def put(fn: Callable[[ChunkWriter], None]) -> None:
            cases[name] = fn

        return put

    @case("log_time at and beyond 2^63")
    def _(w: ChunkWriter) -> None:
        _meta(w)
        _events(w, _events_channel(w), [0, 2**63 - 1, 2**63, 2**64 - 1])

    @case("out-of-order and duplicate timestamps")
    def _(w: ChunkWriter) -> None:
        _meta(w)
        _events(w, _events_channel(w), [5, 3, 3, 9, 0, 9])

    for name, topics in {
        "300-character topic": ["/" + "x" * 300],
        "topic with NUL": ["/a\x00b"],
        "topics of one file name": ["/joint_states/", "/joint_states", "/a/b", "/a__b"],
        "two channels on one topic": ["/events", "/events"],
        "long topics sharing a prefix": ["/" + "y" * 150 + "1", "/" + "y" * 150 + "2"],
        "empty topic": [""],
    }.items():

        @case(name)
        def _(w: ChunkWriter, topics: list[str] = topics) -> None:
            _meta(w)
            for k, topic in enumerate(topics):
                _events(w, _events_channel(w, topic), [k, k + 10])

    for name, run in {
        "run.phases not JSON": {"phases": "[hold"},
        "run.phases of numbers": {"phases": "[1, 2]"},
        "run.period_ns not a number": {"period_ns": "fast"},
        "run.d_move_m not a list": {"d_move_m": '{"a": 1}'},
    }.items():

        @case(name)
        def _(w: ChunkWriter, run: dict[str, str] = run) -> None:
            _meta(w, **run)
            _events(w, _events_channel(w), [0, 1])

    @case("controller.params not JSON")
    def _(w: ChunkWriter) -> None:
        _meta(w)
        w.add_metadata("controller", {"ref": "proposed", "params": "{not json"})
        _events(w, _events_channel(w), [0])

    @case("non-UTF-8 geometry.toml")
    def _(w: ChunkWriter) -> None:
        _meta(w)
        w.add_attachment(0, 0, "geometry.toml", "application/toml", b"\xff\xfe femur = 1")
        _events(w, _events_channel(w), [0])

    @case("bad /events body")
    def _(w: ChunkWriter) -> None:
        _meta(w)
        cid = _events_channel(w)
        w.add_message(cid, 0, b"\x00\x01\x00\x00\xff\xff\xff\x7f")

    @case("schemaless channel on an unknown topic")
    def _(w: ChunkWriter) -> None:
        _meta(w)
        cid = w.register_channel("/mystery", "", 0)
        w.add_message(cid, 0, b"opaque bytes")

    @case("metadata only")
    def _(w: ChunkWriter) -> None:
        _meta(w, phases='["hold"]')

    @case("schema that does not parse")
    def _(w: ChunkWriter) -> None:
        _meta(w)
        sid = w.register_schema("bad/msg/Bad", "ros2msg", b"int32[ x\n===\n\xff")
        cid = w.register_channel("/bad", "cdr", sid)
        w.add_message(cid, 0, b"\x00\x01\x00\x00")

    @case("messages before their channel")
    def _(w: ChunkWriter) -> None:
        _meta(w)
        for t in range(3):
            w.add_message(1, t, event_payload(t, 20, "early"))
        w.close_chunk()
        _events_channel(w)

    @case("messages of an unknown channel id")
    def _(w: ChunkWriter) -> None:
        _meta(w)
        cid = _events_channel(w)
        _events(w, cid, [0])
        w.add_message(7, 1, b"who am I")

    @case("joint states of the wrong shape")
    def _(w: ChunkWriter) -> None:
        _meta(w)
        name = "sensor_msgs/msg/JointState"
        sid = w.register_schema(name, "ros2msg", schema.MSGDEFS[name].encode())
        cid = w.register_channel("/joint_states", "cdr", sid)
        sec, nsec = stamp(0)
        layout = schema.joint_state_layout(names=("a", "b"))
        w.add_message(cid, 0, layout.encode(sec, nsec, [1.0, 2.0], [0.0, 0.0], [0.0, 0.0]))

    paths = []
    for k, (name, build) in enumerate(cases.items()):
        path = out / f"crafted_{k}.mcap"
        _writer_file(path, build)
        paths.append((name, path))
    return paths
