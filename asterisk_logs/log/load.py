"""Open a log into pandas DataFrames, one per channel.

Every frame has the log time [ns] as its index (``log_time_ns``), ``time_s`` since the first
message of the log, and one column per field and leg (``position/leg0/j1``, ``p_z/leg3``,
``s_z/leg0``...). Our fixed-layout channels decode columnar (one ``numpy.frombuffer`` per
channel, :mod:`asterisk_logs.log.cdr`); any other channel goes through the generic ROS 2 decoder
of mcap-ros2-support. A file of another schema major version is refused; a damaged or truncated
file (any failed check of :mod:`asterisk_logs.log.scan`, or metadata the tools cannot read,
:mod:`asterisk_logs.log.metadata`) loads what is readable with a :class:`LogDamageWarning`
saying what failed (``strict``: raise :class:`LogDamageError` instead).

A topic carried by several channels names each of them ``topic#<channel id>``.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd
from mcap.records import Attachment, Channel

from asterisk_logs.log import schema
from asterisk_logs.log.cdr import FixedLayout
from asterisk_logs.log.columns import FAST, FIXED_SCHEMAS
from asterisk_logs.log.errors import LogDamageError, LogFormatError, MissingAttachmentError
from asterisk_logs.log.metadata import check_metadata, parse_json, recovery_marks
from asterisk_logs.log.read import scan
from asterisk_logs.log.scan import ChannelData, Scan

__all__ = [
    "FIXED_SCHEMAS",
    "Log",
    "LogDamageError",
    "LogDamageWarning",
    "LogFormatError",
    "open_log",
]


class LogDamageWarning(UserWarning):
    """A log was damaged or truncated; the message says what was lost."""


def _flatten(prefix: str, value: Any, out: dict[str, Any]) -> None:
    """Flatten a decoded ROS message into scalar columns (generic path)."""
    if hasattr(value, "__slots__") and value.__slots__:
        for name in value.__slots__:
            _flatten(f"{prefix}/{name}" if prefix else name, getattr(value, name), out)
    elif isinstance(value, list | tuple | np.ndarray):
        for i, item in enumerate(value):
            _flatten(f"{prefix}[{i}]", item, out)
    else:
        out[prefix] = value


def _named(s: Scan) -> dict[str, ChannelData]:
    """The channels by name: the topic, or ``topic#id`` for a topic of several channels."""
    seen: dict[str, int] = {}
    for c in s.channels.values():
        seen[c.channel.topic] = seen.get(c.channel.topic, 0) + 1
    return {
        (c.channel.topic if seen[c.channel.topic] == 1 else f"{c.channel.topic}#{cid}"): c
        for cid, c in s.channels.items()
    }


class Log:
    """A log opened for analysis (module docstring)."""

    def __init__(
        self, path: str | Path, topics: list[str] | None = None, strict: bool = False
    ) -> None:
        self.path = Path(path)
        self._scan: Scan = scan(self.path, set(topics) if topics is not None else None)
        s = self._scan
        self.metadata = s.metadata
        #: Every failed check: the scan's, then the metadata's.
        self.problems = [*s.problems, *check_metadata(s.metadata)]
        failed, self.unchecked = recovery_marks(s.metadata)
        #: The problems a recovered log carries from the log it was rescued from.
        self.recovered_failed = [f"recovered with a failed check: {f}" for f in failed]
        self.problems += self.recovered_failed
        self.damage = "; ".join(self.problems) if self.problems else None
        if self.damage is not None:
            text = f"{self.path}: {self.damage}"
            if strict:
                raise LogDamageError(
                    text, f"rescue what is readable: asterisk recover {self.path} --out fixed.mcap"
                )
            warnings.warn(f"{text}; loaded what is readable", LogDamageWarning, stacklevel=3)
        self._check_version()
        self._channels = _named(s)
        first = [min(c.times) for c in self._channels.values() if c.times]
        self.start_ns = min(first) if first else 0
        last = [max(c.times) for c in self._channels.values() if c.times]
        self.end_ns = max(last) if last else 0

    def _check_version(self) -> None:
        meta = self.metadata.get("schema")
        if meta is None:
            if self.damage is None:
                raise LogFormatError(
                    f"{self.path} has no 'schema' metadata record",
                    "open logs written by asterisk record",
                )
            return
        version = meta.get("version", "")
        major = version.split(".")[0]
        ours = schema.SCHEMA_VERSION.split(".")[0]
        if not major.isdigit() and self.damage is not None:
            return  # a damaged record (named in the damage), not another version
        if major != ours:
            raise LogFormatError(
                f"{self.path} uses log schema {version}; this asterisk-logs reads {ours}.x",
                "install the asterisk-logs version that wrote it, or convert the log",
            )

    def phases(self) -> list[str]:
        """The run's phase names (empty when absent or unreadable: a damage already named)."""
        text = self.metadata.get("run", {}).get("phases", "[]")
        if check_metadata({"run": {"phases": text}}):
            return []
        phases: list[str] = parse_json(text)
        return phases

    # ----------------------------------------------------------------- info
    @property
    def topics(self) -> list[str]:
        """Topics of the log, in channel order."""
        return list(self._channels)

    def channel_ids(self) -> list[tuple[str, int]]:
        """(topic, channel id) of every channel, in the order of :attr:`topics`."""
        return [(c.channel.topic, c.channel.id) for c in self._channels.values()]

    def channel(self, name: str) -> Channel:
        """The channel record of a channel name (:attr:`topics`)."""
        return self.channel_data(name).channel

    def channel_data(self, name: str) -> ChannelData:
        """The messages of a channel name (:attr:`topics`); :class:`LogFormatError` names the
        channels there are when it is not one."""
        ch = self._channels.get(name)
        if ch is not None:
            return ch
        shared = [n for n in self.topics if n.startswith(f"{name}#")]
        if shared:
            raise LogFormatError(
                f"{self.path}: {len(shared)} channels carry {name!r}",
                f"choose one of {', '.join(map(repr, shared))}",
            )
        raise LogFormatError(
            f"{self.path} has no channel {name!r}",
            f"choose one of {', '.join(map(repr, self.topics)) or '(none)'}",
        )

    def times(self, name: str) -> npt.NDArray[np.int64]:
        """Log times [ns] of a channel's messages, in file order."""
        return np.asarray(self.channel_data(name).times, dtype=np.int64)

    def payloads(self, channel: str | ChannelData) -> list[bytes]:
        """The raw payloads of a channel's messages (by name, or one of :meth:`channels`), in
        file order."""
        ch = self.channel_data(channel) if isinstance(channel, str) else channel
        return [bytes(p) for p in self._scan.payloads(ch)]

    def records(self, name: str) -> npt.NDArray[np.void]:
        """A fixed-layout channel's messages as one structured array (fields of its layout,
        :mod:`asterisk_logs.log.schema`); :class:`LogFormatError` for another channel."""
        ch = self.channel_data(name)
        layout = self.fixed_layout(ch)
        if layout is None:
            raise LogFormatError(
                f"{self.path}: the {name} messages are not of a fixed asterisk-logs layout",
                "read it with frame(), which decodes any ROS 2 message",
            )
        return np.frombuffer(self._scan.payload_bytes(ch), dtype=layout.dtype)

    def channels(self) -> list[ChannelData]:
        """Every channel with its messages, in channel order (to copy them into a new log)."""
        return list(self._scan.channels.values())

    @property
    def attachments(self) -> list[Attachment]:
        """The attachments whose CRC holds, in file order."""
        return list(self._scan.attachments)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last message [s]."""
        return (self.end_ns - self.start_ns) * 1e-9

    def info(self) -> dict[str, Any]:
        """Channels (id, schema, count, rate), duration, metadata, attachments, checks, damage."""
        s = self._scan
        channels = {}
        for name, ch in self._channels.items():
            n = len(ch.times)
            span = (max(ch.times) - min(ch.times)) * 1e-9 if n > 1 else 0.0
            channels[name] = {
                "count": n,
                "schema": ch.schema.name if ch.schema else None,
                "rate_hz": round((n - 1) / span, 3) if span > 0 else None,
                "channel_id": ch.channel.id,
            }
            if ch.unchecked:
                channels[name]["unchecked"] = ch.unchecked
        return {
            "path": str(self.path),
            "duration_s": self.duration_s,
            "channels": channels,
            "unknown_channels": {str(k): len(c.times) for k, c in s.unknown.items()},
            "metadata": self.metadata,
            "attachments": [
                {"name": a.name, "media_type": a.media_type, "bytes": len(a.data)}
                for a in s.attachments
            ],
            "complete": s.complete,
            "checks": {
                "data_section_crc": s.data_crc,
                "chunks_damaged": len(s.bad_chunks),
                "attachments_failed": [a.name for a in s.bad_attachments],
            },
            "messages_lost": s.messages_lost,
            "damage": self.damage,
            "problems": self.problems,
            "notes": [*s.notes, *(f"recovered unchecked: {u}" for u in self.unchecked)],
        }

    def attachment(self, name: str) -> bytes:
        """The data of an attachment (``geometry.toml``, ``model.mjcf.xml``)."""
        for a in self._scan.attachments:
            if a.name == name:
                return bytes(a.data)
        failed = any(a.name == name for a in self._scan.bad_attachments)
        raise MissingAttachmentError(
            f"{self.path}: attachment {name!r} " + ("fails its CRC" if failed else "is missing"),
            "record the log again" if not failed else f"asterisk recover {self.path}",
        )

    # ----------------------------------------------------------------- data
    def frame(
        self, topic: str, start_s: float | None = None, end_s: float | None = None
    ) -> pd.DataFrame:
        """The DataFrame of one channel, optionally limited to [start_s, end_s] of log time."""
        ch = self.channel_data(topic)
        times = ch.log_times()
        index = None
        if start_s is not None or end_s is not None:
            lo = self.start_ns + (-math.inf if start_s is None else start_s * 1e9)
            hi = self.start_ns + (math.inf if end_s is None else end_s * 1e9)
            index = np.flatnonzero((times >= lo) & (times <= hi))
            times = times[index]
        columns = self._decode(ch, index)
        frame = pd.DataFrame(columns, index=pd.Index(times, name="log_time_ns"))
        frame.insert(0, "time_s", (times - self.start_ns) * 1e-9)
        if topic == "/controller/state" and "phase" in frame:
            phases = self.phases()
            if phases:
                frame["phase"] = pd.Categorical.from_codes(
                    np.minimum(frame["phase"].to_numpy(), len(phases) - 1), categories=phases
                )
        return frame

    def frames(
        self,
        topics: list[str] | None = None,
        start_s: float | None = None,
        end_s: float | None = None,
    ) -> dict[str, pd.DataFrame]:
        """DataFrames of several channels (default: all)."""
        return {t: self.frame(t, start_s, end_s) for t in (topics or self.topics)}

    def _decode(self, ch: ChannelData, index: npt.NDArray[np.int64] | None) -> dict[str, Any]:
        name = ch.schema.name if ch.schema else ""
        fast = FAST.get(name)
        layout = self.fixed_layout(ch)
        if fast is not None and layout is not None:
            columns = fast[1]
            if index is not None and index.size == 0:
                return columns(np.zeros(0, dtype=layout.dtype))
            arr = np.frombuffer(self._scan.payload_bytes(ch, index), dtype=layout.dtype)
            return columns(arr)
        return self._decode_generic(ch, index)

    def fixed_layout(self, ch: ChannelData) -> FixedLayout | None:
        """The fixed layout (of this or an older schema) every message of ``ch`` has, or None."""
        fast = FAST.get(ch.schema.name if ch.schema else "")
        if fast is None or not ch.times:
            return None
        first = self._scan.payloads(ch, np.array([0]))[0]
        sizes = {n for _, _, n in ch.where}
        for layout in fast[0]:
            if sizes == {layout.message_size} and layout.matches(first):
                return layout
        return None

    def _decode_generic(
        self, ch: ChannelData, index: npt.NDArray[np.int64] | None
    ) -> dict[str, Any]:
        from mcap_ros2.decoder import DecoderFactory  # noqa: PLC0415

        if ch.schema is None:
            raise LogFormatError(f"channel {ch.channel.topic} has no schema", "")
        try:
            decoder = DecoderFactory().decoder_for(ch.channel.message_encoding, ch.schema)
        except Exception as err:
            raise LogFormatError(
                f"{self.path}: schema {ch.schema.name!r} of {ch.channel.topic!r} does not parse "
                f"({type(err).__name__}: {err})",
                "the schema is damaged or not ros2msg",
            ) from err
        if decoder is None:
            raise LogFormatError(
                f"channel {ch.channel.topic}: no decoder for {ch.channel.message_encoding!r}",
                "",
            )
        rows = []
        for k, payload in enumerate(self._scan.payloads(ch, index)):
            out: dict[str, Any] = {}
            try:
                _flatten("", decoder(bytes(payload)), out)
            except Exception as err:
                raise LogFormatError(
                    f"{self.path}: message {k} of {ch.channel.topic!r} does not decode as "
                    f"{ch.schema.name} ({type(err).__name__}: {err})",
                    "the message is damaged or not of its schema",
                ) from err
            rows.append(out)
        if not rows:
            return {}
        keys = list(rows[0])
        return {k: [r.get(k) for r in rows] for k in keys}


def open_log(path: str | Path, topics: list[str] | None = None, strict: bool = False) -> Log:
    """Open a log (see :class:`Log`)."""
    return Log(path, topics=topics, strict=strict)
