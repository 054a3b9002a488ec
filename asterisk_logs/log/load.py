"""Open a log into pandas DataFrames, one per channel.

Every frame has the log time [ns] as its index (``log_time_ns``), ``time_s`` since the first
message of the log, and one column per field and leg (``position/leg0/j1``, ``p_z/leg3``,
``s_z/leg0``...). Our fixed-layout channels decode columnar (one ``numpy.frombuffer`` per
channel, :mod:`asterisk_logs.log.cdr`); any other channel goes through the generic ROS 2 decoder
of mcap-ros2-support. A file of another schema major version is refused; a damaged or truncated
file loads up to the damage with a :class:`LogDamageWarning` saying what was lost (``strict``:
raise instead).
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from asterisk_logs.errors import AsteriskError
from asterisk_logs.geometry import N_JOINTS, N_LEGS
from asterisk_logs.log import schema
from asterisk_logs.log.cdr import FixedLayout
from asterisk_logs.log.scan import ChannelData, LogFormatError, Scan, scan

__all__ = ["FIXED_SCHEMAS", "Log", "LogDamageWarning", "LogFormatError", "open_log"]

_LEGS = [f"leg{i}" for i in range(N_LEGS)]


class LogDamageWarning(UserWarning):
    """A log was damaged or truncated; the message says what was lost."""


class LogDamageError(LogFormatError):
    """A log is damaged (strict loading)."""


def _per_leg(name: str, values: npt.NDArray[Any], axes: str = "") -> dict[str, Any]:
    """Columns of a (n, 6*len(axes)) or (n, 6) array: ``name_x/leg0`` ... or ``name/leg0``."""
    out: dict[str, Any] = {}
    if not axes:
        for i, leg in enumerate(_LEGS):
            out[f"{name}/{leg}"] = values[:, i]
        return out
    k = len(axes)
    for i, leg in enumerate(_LEGS):
        for j, axis in enumerate(axes):
            out[f"{name}_{axis}/{leg}"] = values[:, k * i + j]
    return out


def _joint_columns(arr: npt.NDArray[np.void]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for field in ("position", "velocity", "effort"):
        values = arr[field]
        for j, name in enumerate(schema.JOINT_NAMES):
            out[f"{field}/{name}"] = values[:, j]
    return out


def _state_columns(arr: npt.NDArray[np.void]) -> dict[str, Any]:
    out: dict[str, Any] = {"tick": arr["tick"].astype(np.int64), "phase": arr["phase"]}
    out["held"] = arr["held"]
    for name in ("p", "p_d", "e"):
        out |= _per_leg(name, arr[name], "xyz")
    q = arr["q_cmd"]
    for i, leg in enumerate(_LEGS):
        for k in range(N_JOINTS):
            out[f"q_cmd/{leg}/j{k + 1}"] = q[:, N_JOINTS * i + k]
    out |= _per_leg("s_d", arr["s_d"], "xz")
    for name in ("e_norm", "s_x", "s_z", "f_m"):
        out |= _per_leg(name, arr[name])
    out |= {f"reachable/{leg}": arr["reachable"][:, i] != 0 for i, leg in enumerate(_LEGS)}
    p_ave = arr["p_ave"]
    for g, group in enumerate(("upper", "lower")):
        out[f"p_ave_x/{group}"] = p_ave[:, 2 * g]
        out[f"p_ave_z/{group}"] = p_ave[:, 2 * g + 1]
    for name in ("f_x1", "f_x2", "e_zsum", "d_move", "z_ref"):
        out[name] = arr[name]
    if "role" in (arr.dtype.names or ()):  # schema 1.1
        out |= _per_leg("role", arr["role"])
    return out


def _contact_columns(arr: npt.NDArray[np.void]) -> dict[str, Any]:
    out = _per_leg("force", arr["force"], "xyz")
    out |= _per_leg("rung", arr["rung"])
    for j, axis in enumerate("xyz"):
        out[f"body_{axis}"] = arr["body_position"][:, j]
    for j, axis in enumerate("wxyz"):
        out[f"body_q{axis}"] = arr["body_orientation"][:, j]
    return out


def _tf_columns(arr: npt.NDArray[np.void]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, (_, child) in enumerate(schema.robot_frames()):
        t = arr[f"t{k}_translation"]
        r = arr[f"t{k}_rotation"]
        for j, axis in enumerate("xyz"):
            out[f"{child}/{axis}"] = t[:, j]
        for j, axis in enumerate("xyzw"):
            out[f"{child}/q{axis}"] = r[:, j]
    return out


def _bus_columns(arr: npt.NDArray[np.void]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for field in ("latency_us", "timeouts", "corrupt", "error_bits"):
        for j, name in enumerate(schema.JOINT_NAMES):
            out[f"{field}/{name}"] = arr[field][:, j]
    out["cycle_period_s"] = arr["cycle_period_s"]
    out["overruns"] = arr["overruns"]
    return out


#: Schema name -> (fixed layout, columns of its structured array) for our channels.
_Columns = Callable[[npt.NDArray[np.void]], dict[str, Any]]
#: Schema name -> the fixed layouts its messages may have (newest first) and their columns.
_FAST: dict[str, tuple[tuple[FixedLayout, ...], _Columns]] = {
    "sensor_msgs/msg/JointState": ((schema.joint_state_layout(),), _joint_columns),
    "asterisk_msgs/msg/ControllerState": (
        (schema.CONTROLLER_STATE, schema.CONTROLLER_STATE_1_0),
        _state_columns,
    ),
    "asterisk_msgs/msg/ContactForces": ((schema.CONTACT_FORCES,), _contact_columns),
    "tf2_msgs/msg/TFMessage": ((schema.tf_layout(schema.robot_frames()),), _tf_columns),
    "asterisk_msgs/msg/BusStats": ((schema.BUS_STATS,), _bus_columns),
}
#: Schemas read through a fixed layout: a message of another shape is not an asterisk-logs one.
FIXED_SCHEMAS = frozenset(_FAST)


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


class Log:
    """A log opened for analysis (module docstring)."""

    def __init__(
        self, path: str | Path, topics: list[str] | None = None, strict: bool = False
    ) -> None:
        self.path = Path(path)
        self._scan: Scan = scan(self.path, set(topics) if topics is not None else None)
        s = self._scan
        if s.damage is not None:
            text = f"{self.path}: {s.damage}"
            if not s.complete:
                lost = s.size - s.good_bytes
                text += f" after byte {s.good_bytes} of {s.size} ({lost} bytes)"
            if strict:
                raise LogDamageError(
                    text, f"rescue what is readable: asterisk recover {self.path} --out fixed.mcap"
                )
            warnings.warn(f"{text} lost; loaded what precedes it", LogDamageWarning, stacklevel=3)
        self.damage = s.damage
        self.metadata = s.metadata
        self._check_version()
        self._channels = s.by_topic()
        first = [c.times[0] for c in self._channels.values() if c.times]
        self.start_ns = min(first) if first else 0
        last = [c.times[-1] for c in self._channels.values() if c.times]
        self.end_ns = max(last) if last else 0

    def _check_version(self) -> None:
        meta = self.metadata.get("schema")
        if meta is None:
            if self._scan.damage is None:
                raise LogFormatError(
                    f"{self.path} has no 'schema' metadata record",
                    "open logs written by asterisk record",
                )
            return
        version = meta.get("version", "")
        major = version.split(".")[0]
        ours = schema.SCHEMA_VERSION.split(".")[0]
        if major != ours:
            raise LogFormatError(
                f"{self.path} uses log schema {version}; this asterisk-logs reads {ours}.x",
                "install the asterisk-logs version that wrote it, or convert the log",
            )

    # ----------------------------------------------------------------- info
    @property
    def topics(self) -> list[str]:
        """Topics of the log, in channel order."""
        return list(self._channels)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last message [s]."""
        return (self.end_ns - self.start_ns) * 1e-9

    def info(self) -> dict[str, Any]:
        """Channels (schema, count, rate), duration, metadata, attachments, damage."""
        channels = {}
        for topic, ch in self._channels.items():
            n = len(ch.times)
            span = (ch.times[-1] - ch.times[0]) * 1e-9 if n > 1 else 0.0
            channels[topic] = {
                "count": n,
                "schema": ch.schema.name if ch.schema else None,
                "rate_hz": round((n - 1) / span, 3) if span > 0 else None,
            }
        return {
            "path": str(self.path),
            "duration_s": self.duration_s,
            "channels": channels,
            "metadata": self.metadata,
            "attachments": [
                {"name": a.name, "media_type": a.media_type, "bytes": len(a.data)}
                for a in self._scan.attachments
            ],
            "complete": self._scan.complete,
            "damage": self.damage,
        }

    def attachment(self, name: str) -> bytes:
        """The data of an attachment (``geometry.toml``, ``model.mjcf.xml``)."""
        for a in self._scan.attachments:
            if a.name == name:
                return bytes(a.data)
        raise KeyError(name)

    # ----------------------------------------------------------------- data
    def frame(
        self, topic: str, start_s: float | None = None, end_s: float | None = None
    ) -> pd.DataFrame:
        """The DataFrame of one channel, optionally limited to [start_s, end_s] of log time."""
        ch = self._channels.get(topic)
        if ch is None:
            raise LogFormatError(
                f"{self.path} has no channel {topic!r}",
                f"choose one of {', '.join(self.topics) or '(none)'}",
            )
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
            phases = json.loads(self.metadata.get("run", {}).get("phases", "[]"))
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
        fast = _FAST.get(name)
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
        fast = _FAST.get(ch.schema.name if ch.schema else "")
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
        decoder = DecoderFactory().decoder_for(ch.channel.message_encoding, ch.schema)
        if decoder is None:
            raise LogFormatError(
                f"channel {ch.channel.topic}: no decoder for {ch.channel.message_encoding!r}",
                "",
            )
        rows = []
        for payload in self._scan.payloads(ch, index):
            out: dict[str, Any] = {}
            _flatten("", decoder(bytes(payload)), out)
            rows.append(out)
        if not rows:
            return {}
        keys = list(rows[0])
        return {k: [r.get(k) for r in rows] for k in keys}


def open_log(path: str | Path, topics: list[str] | None = None, strict: bool = False) -> Log:
    """Open a log (see :class:`Log`)."""
    try:
        return Log(path, topics=topics, strict=strict)
    except AsteriskError:
        raise
