"""What the views of one run read from its log: channel frames (decoded once per build), the
time columns, the body pose, the rungs, and the world frame; the views are in
:mod:`replay.views`."""

from __future__ import annotations

import re
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import rerun as rr

from asterisk_logs.errors import ParameterError
from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import FloatArray
from asterisk_logs.log.load import FIXED_SCHEMAS, Log, LogDamageWarning
from asterisk_logs.log.model import recorded_model
from asterisk_logs.log.scan import LogFormatError

__all__ = [
    "LEG_COLORS",
    "MM",
    "RunData",
    "clear_caches",
    "run_names",
    "rungs",
    "series",
    "world_points",
]

#: One colour per leg, the same in every view (RGB).
LEG_COLORS = (
    (230, 25, 75),
    (60, 180, 75),
    (0, 130, 200),
    (245, 130, 48),
    (145, 30, 180),
    (70, 200, 200),
)
#: On screen lengths are in mm and angles in deg, as the CLI's summaries (the 3D view in m).
MM = 1e3


def run_names(paths: Sequence[str | Path]) -> list[str]:
    """Entity-safe, unique names for the runs (file stems)."""
    out: list[str] = []
    for p in paths:
        base = re.sub(r"[^A-Za-z0-9_-]+", "_", Path(p).stem) or "run"
        name, k = base, 2
        while name in out:
            name, k = f"{base}_{k}", k + 1
        out.append(name)
    return out


def _indexes(frame: pd.DataFrame, ticks: FloatArray | None = None) -> list[rr.TimeColumn]:
    tick = frame["tick"].to_numpy() if ticks is None and "tick" in frame else ticks
    if tick is None:
        tick = np.arange(len(frame))
    return [
        rr.TimeColumn("time", duration=frame["time_s"].to_numpy()),
        rr.TimeColumn("tick", sequence=np.asarray(tick, dtype=np.int64)),
    ]


def series(  # noqa: PLR0917 (one time series)
    rec: rr.RecordingStream,
    path: str,
    name: str,
    color: tuple[int, int, int],
    index: Any,
    values: Any,
) -> None:
    rec.log(path, rr.SeriesLines(names=name, colors=[color]), static=True)
    rr.send_columns(
        path, indexes=index, columns=rr.Scalars.columns(scalars=np.asarray(values)), recording=rec
    )


_CACHE: dict[tuple[int, str], pd.DataFrame] = {}


def _frame(
    log: Log, topic: str, start: float | None = None, end: float | None = None
) -> pd.DataFrame:
    """A channel's frame, decoded once per log and view build, then windowed."""
    key = (id(log), topic)
    frame = _CACHE.get(key)
    if frame is None:
        ch = log.channel_data(topic) if topic in log.topics else None
        ours = ch is not None and ch.schema is not None and ch.schema.name in FIXED_SCHEMAS
        if ours and ch is not None and ch.times and log.fixed_layout(ch) is None:
            raise LogFormatError(
                f"{log.path}: the {topic} messages are not the asterisk-logs layout",
                "view shows logs written by asterisk record (schema 1.0 or 1.1)",
            )
        frame = log.frame(topic)
        if not frame.index.is_monotonic_increasing:  # written out of order: show it in time
            warnings.warn(
                f"{log.path}: the {topic} messages are not in time order; shown sorted",
                LogDamageWarning,
                stacklevel=2,
            )
            frame = frame.sort_index(kind="stable")
        _CACHE[key] = frame
    if start is None and end is None:
        return frame
    t = frame["time_s"]
    mask = (t >= (-np.inf if start is None else start)) & (t <= (np.inf if end is None else end))
    return frame[mask.to_numpy()]


_POSES: dict[tuple[int, bytes], tuple[FloatArray, FloatArray]] = {}


def _body_pose(log: Log, times: np.ndarray) -> tuple[FloatArray, FloatArray]:
    """Body position (T, 3) and rotation matrices (T, 3, 3) at ``times`` from /tf (cached)."""
    key = (id(log), np.asarray(times, dtype=np.int64).tobytes())
    if key not in _POSES:
        _POSES[key] = _body_pose_uncached(log, times)
    return _POSES[key]


def _body_pose_uncached(log: Log, times: np.ndarray) -> tuple[FloatArray, FloatArray]:
    n = len(times)
    if "/tf" not in log.topics:
        return np.zeros((n, 3)), np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    tf = _frame(log, "/tf").reindex(times, method="nearest")
    pos = tf[["body/x", "body/y", "body/z"]].to_numpy()
    x, y, z, w = (tf[f"body/q{a}"].to_numpy() for a in "xyzw")
    rot = np.empty((n, 3, 3))
    rot[:, 0] = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1)
    rot[:, 1] = np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1)
    rot[:, 2] = np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)
    return pos, rot


def rungs(log: Log, model: RobotModel) -> list[list[list[float]]]:
    """Rung segments in the world frame: from the simulation's MJCF, else one rung spacing
    above and at the body's start height, at the body distance."""
    try:
        root = ET.fromstring(log.attachment("model.mjcf.xml").decode())
        out = []
        for geom in root.iter("geom"):
            if geom.get("name", "").startswith("rung"):
                v = [float(t) for t in geom.get("fromto", "").split()]
                out.append([v[:3], v[3:]])
        if out:
            return out
    except (KeyError, ET.ParseError, ValueError):
        pass
    d, h, l_ = (
        model.ladder.body_distance_m,
        model.upper_rung_end_height_m,
        model.ladder.rung_spacing_m,
    )
    return [[[d, -0.35, z], [d, 0.35, z]] for z in (h, h + l_)]


def world_points(pos: FloatArray, rot: FloatArray, body_points: FloatArray) -> FloatArray:
    """Body-frame points (T, ..., 3) to the world frame."""
    flat = body_points.reshape(len(body_points), -1, 3)
    out = np.matmul(flat, np.swapaxes(rot, 1, 2)) + pos[:, None, :]  # R p for every point
    result: FloatArray = out.reshape(body_points.shape)
    return result


def _state_in(log: Log, start: float | None, end: float | None) -> pd.DataFrame:
    """The /controller/state of the window; :class:`ParameterError` if it holds no tick."""
    state = _frame(log, "/controller/state", start, end)
    if state.empty:
        whole = _frame(log, "/controller/state")
        last = float(whole["time_s"].max()) if len(whole) else 0.0
        bounds = [f"--{k} {v:g} s" for k, v in (("start", start), ("end", end)) if v is not None]
        window = f" in {' '.join(bounds)}" if bounds else ""
        raise ParameterError(
            f"{log.path} has no controller state{window} ({len(whole)} ticks, 0-{last:.3f} s)",
            f"give a window inside 0-{last:.3f} s" if len(whole) else "view a recorded run",
        )
    return state


def clear_caches() -> None:
    """Forget the decoded frames and poses (after a recording is built)."""
    _CACHE.clear()
    _POSES.clear()


@dataclass
class RunData:
    """One run of a view build: its log, name and time window, and what several views read
    (each computed once, on first use)."""

    rec: rr.RecordingStream
    run: str
    log: Log
    start: float | None
    end: float | None

    def frame(self, topic: str, windowed: bool = True) -> pd.DataFrame:
        """A channel's frame, in the window (``windowed``) or whole."""
        if windowed:
            return _frame(self.log, topic, self.start, self.end)
        return _frame(self.log, topic)

    @cached_property
    def state(self) -> pd.DataFrame:
        """/controller/state in the window (:class:`ParameterError` when it holds no tick)."""
        return _state_in(self.log, self.start, self.end)

    @cached_property
    def idx(self) -> list[rr.TimeColumn]:
        """The time and tick columns of the state's ticks."""
        return _indexes(self.state)

    @cached_property
    def joints(self) -> pd.DataFrame:
        """/joint_states in the window."""
        return self.frame("/joint_states")

    @cached_property
    def jidx(self) -> list[rr.TimeColumn]:
        """The time and tick columns of the joint readings."""
        ticks = self.state["tick"].reindex(self.joints.index, method="nearest").to_numpy()
        return _indexes(self.joints, ticks)

    @cached_property
    def model(self) -> RobotModel:
        """The robot the log was recorded with."""
        return recorded_model(self.log)

    @cached_property
    def state_pose(self) -> tuple[FloatArray, FloatArray]:
        """Body position and rotation at the state's ticks."""
        return _body_pose(self.log, self.state.index.to_numpy())

    def legs(self, field: str, axes: str = "xyz") -> FloatArray:
        """A per-leg vector field of the state (``p``, ``p_d``) as (T, 6, len(axes))."""
        columns = [f"{field}_{a}/leg{i}" for i in range(6) for a in axes]
        values: FloatArray = self.state[columns].to_numpy(dtype=np.float64)
        return values.reshape(-1, 6, len(axes))

    def to_world(self, points: FloatArray) -> FloatArray:
        """Body-frame points (T, ..., 3) of the state's ticks to the world frame."""
        return world_points(*self.state_pose, points)

    def body_pose(self, times: np.ndarray) -> tuple[FloatArray, FloatArray]:
        """Body position and rotation at ``times`` (from /tf)."""
        return _body_pose(self.log, times)
