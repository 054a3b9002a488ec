"""Rerun views of logs: Fig. 8-10 traces, support flags, joints, forces, the robot in 3D.

Everything is sent column-wise (``rr.send_columns``) on two timelines, ``time`` (duration since
the start of each log) and ``tick``. Several logs overlay: each is a *run* named after its file,
under the same figure entities (``/fig8/<run>/leg0`` ...). Series are named ``<run> leg i`` with one
colour per leg in every view. The blueprint titles the views after the paper's figures.
"""

from __future__ import annotations

import re
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import rerun as rr
import rerun.blueprint as rrb

from asterisk_logs.errors import ParameterError
from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import FloatArray, kinematics
from asterisk_logs.log.load import FIXED_SCHEMAS, Log, LogDamageWarning
from asterisk_logs.log.model import recorded_model
from asterisk_logs.log.scan import LogFormatError
from replay.gait_views import send_gait

__all__ = ["LEG_COLORS", "MM", "blueprint", "build_recording", "run_names"]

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
#: Length of 1 N of force in the 3D view [m].
FORCE_SCALE = 0.004
#: Length of a supporting-direction arrow [m].
SUPPORT_LENGTH = 0.05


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


def _series(  # noqa: PLR0917 (one time series)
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


def _model(log: Log) -> RobotModel:
    return recorded_model(log)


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


def _rungs(log: Log, model: RobotModel) -> list[list[list[float]]]:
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


def _world(pos: FloatArray, rot: FloatArray, body_points: FloatArray) -> FloatArray:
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


def _send_run(
    rec: rr.RecordingStream, run: str, log: Log, start: float | None, end: float | None
) -> None:
    state = _state_in(log, start, end)
    idx = _indexes(state)
    for i in range(6):
        color, leg = LEG_COLORS[i], f"leg{i}"
        label = f"{run} leg {i}"
        _series(rec, f"/fig8/{run}/{leg}", label, color, idx, state[f"f_m/{leg}"] * MM)
        _series(rec, f"/fig9/{run}/{leg}", label, color, idx, state[f"e_norm/{leg}"] * MM)
        _series(rec, f"/fig10/{run}/{leg}", label, color, idx, state[f"e_z/{leg}"] * MM)
        _series(rec, f"/support/s_z/{run}/{leg}", label, color, idx, state[f"s_z/{leg}"])
        _series(rec, f"/support/s_x/{run}/{leg}", label, color, idx, state[f"s_x/{leg}"])
    joints = _frame(log, "/joint_states", start, end)
    jidx = _indexes(joints, state["tick"].reindex(joints.index, method="nearest").to_numpy())
    cmds = _frame(log, "/joint_commands", start, end) if "/joint_commands" in log.topics else None
    for i in range(6):
        for k in (1, 2, 3):
            name = f"leg{i}/j{k}"
            _series(
                rec,
                f"/joints/{run}/{name}/measured",
                f"{run} leg {i} J{k}",
                LEG_COLORS[i],
                jidx,
                np.degrees(joints[f"position/{name}"]),
            )
            if cmds is not None:
                _series(
                    rec,
                    f"/joints/{run}/{name}/commanded",
                    f"{run} leg {i} J{k} commanded",
                    LEG_COLORS[i],
                    jidx,
                    np.degrees(cmds[f"position/{name}"].reindex(joints.index)),
                )
    model = _model(log)
    kin = kinematics(model)
    q = joints[[f"position/leg{i}/j{j}" for i in range(6) for j in (1, 2, 3)]].to_numpy()
    q = q.reshape(-1, 6, 3)
    pos, rot = _body_pose(log, joints.index.to_numpy())
    chain = _world(pos, rot, kin.joint_positions(q))  # (T, 6, 4, 3)
    j1 = chain[:, :, 0]
    n = len(q)
    strips = chain.reshape(-1, 4, 3).astype(np.float32)  # one ndarray: rerun's fast path
    rr.send_columns(
        f"/world/{run}/legs",
        indexes=jidx,
        columns=rr.LineStrips3D.columns(
            strips=strips, colors=np.tile(LEG_COLORS, (n, 1))
        ).partition([6] * n),
        recording=rec,
    )
    body = np.concatenate([j1, j1[:, :1]], axis=1)
    rr.send_columns(
        f"/world/{run}/body",
        indexes=jidx,
        columns=rr.LineStrips3D.columns(strips=body.astype(np.float32)).partition([1] * n),
        recording=rec,
    )
    feet = chain[:, :, 3]
    rr.send_columns(
        f"/world/{run}/feet/actual",
        indexes=jidx,
        columns=rr.Points3D.columns(
            positions=feet.reshape(-1, 3), colors=np.tile(LEG_COLORS, (n, 1))
        ).partition([6] * n),
        recording=rec,
    )
    spose, srot = _body_pose(log, state.index.to_numpy())
    p_d = state[[f"p_d_{a}/leg{i}" for i in range(6) for a in "xyz"]].to_numpy().reshape(-1, 6, 3)
    p = state[[f"p_{a}/leg{i}" for i in range(6) for a in "xyz"]].to_numpy().reshape(-1, 6, 3)
    ns = len(state)
    rr.send_columns(
        f"/world/{run}/feet/commanded",
        indexes=idx,
        columns=rr.Points3D.columns(
            positions=_world(spose, srot, p_d).reshape(-1, 3), radii=np.full(6 * ns, 0.006)
        ).partition([6] * ns),
        recording=rec,
    )
    s_d = np.zeros((ns, 6, 3))
    s_d[..., 0] = state[[f"s_d_x/leg{i}" for i in range(6)]].to_numpy()
    s_d[..., 2] = state[[f"s_d_z/leg{i}" for i in range(6)]].to_numpy()
    rr.send_columns(
        f"/world/{run}/supporting_direction",
        indexes=idx,
        columns=rr.Arrows3D.columns(
            origins=_world(spose, srot, p).reshape(-1, 3),
            vectors=np.einsum("tij,tkj->tki", srot, s_d).reshape(-1, 3) * SUPPORT_LENGTH,
            colors=np.tile(LEG_COLORS, (ns, 1)),
        ).partition([6] * ns),
        recording=rec,
    )
    if "/sim/contact_forces" in log.topics:
        _send_forces(rec, run, log, state, idx, model, start, end)
    send_gait(
        rec, run, log, state, idx, lambda pts: _world(spose, srot, pts), np.asarray(LEG_COLORS)
    )
    if "/events" in log.topics:
        ev = _frame(log, "/events", start, end)
        if len(ev):
            rr.send_columns(
                f"/events/{run}",
                indexes=[rr.TimeColumn("time", duration=ev["time_s"].to_numpy())],
                columns=rr.TextLog.columns(text=list(ev["msg"]), level=["INFO"] * len(ev)),
                recording=rec,
            )


def _send_forces(  # noqa: PLR0917 (internal)
    rec: rr.RecordingStream,
    run: str,
    log: Log,
    state: pd.DataFrame,
    idx: Any,
    model: RobotModel,
    start: float | None,
    end: float | None,
) -> None:
    """True hook forces (truth) beside the estimate from the servo position errors."""
    from sim.servo import ServoModel  # noqa: PLC0415

    contact = _frame(log, "/sim/contact_forces", start, end).reindex(state.index)
    joints = _frame(log, "/joint_states").reindex(state.index)
    cmds = (
        _frame(log, "/joint_commands").reindex(state.index)
        if "/joint_commands" in log.topics
        else None
    )
    k = kinematics(model)
    names = [f"leg{i}/j{j}" for i in range(6) for j in (1, 2, 3)]
    q = joints[[f"position/{n}" for n in names]].to_numpy().reshape(-1, 6, 3)
    est = np.full((len(q), 6, 3), np.nan)
    if cmds is not None and len(q) > 1:
        goal = cmds[[f"position/{n}" for n in names]].to_numpy().reshape(-1, 6, 3)
        servo = ServoModel(model.stall_torque_nm)
        tau = np.clip(servo.kp * (goal[:-1] - q[1:]), -servo.stall_torque_nm, servo.stall_torque_nm)
        jac_t = np.swapaxes(k.jacobian(q[1:]), -1, -2)
        ok = np.abs(np.linalg.det(jac_t)) > 1e-5  # far enough from a stretched leg [m^3]
        safe = np.where(ok[..., None, None], jac_t, np.eye(3))
        f = -np.linalg.solve(safe, tau[..., None])[..., 0]
        est[1:] = np.where(ok[..., None], f, np.nan)
    pos, rot = _body_pose(log, state.index.to_numpy())
    true_body = np.einsum(
        "tji,tlj->tli",
        rot,
        contact[[f"force_{a}/leg{i}" for i in range(6) for a in "xyz"]]
        .to_numpy()
        .reshape(-1, 6, 3),
    )
    for i in range(6):
        color = LEG_COLORS[i]
        _series(
            rec,
            f"/forces/{run}/leg{i}/true_z",
            f"{run} leg {i} true F_z",
            color,
            idx,
            true_body[:, i, 2],
        )
        _series(
            rec,
            f"/forces/{run}/leg{i}/estimate_z",
            f"{run} leg {i} estimated F_z",
            color,
            idx,
            est[:, i, 2],
        )
    feet = state[[f"p_{a}/leg{i}" for i in range(6) for a in "xyz"]].to_numpy().reshape(-1, 6, 3)
    world_force = contact[[f"force_{a}/leg{i}" for i in range(6) for a in "xyz"]].to_numpy()
    n = len(state)
    rr.send_columns(
        f"/world/{run}/forces",
        indexes=idx,
        columns=rr.Arrows3D.columns(
            origins=_world(pos, rot, feet).reshape(-1, 3),
            vectors=world_force.reshape(-1, 3) * FORCE_SCALE,
            colors=np.tile(LEG_COLORS, (n, 1)),
        ).partition([6] * n),
        recording=rec,
    )


def blueprint(runs: Sequence[str]) -> rrb.Blueprint:
    """Views titled for the paper's figures."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.TimeSeriesView(origin="/fig8", name="Fig. 8: force margin f_m [mm]"),
                rrb.TimeSeriesView(origin="/fig9", name="Fig. 9: position error E [mm]"),
                rrb.TimeSeriesView(origin="/fig10", name="Fig. 10: position error e_z [mm]"),
            ),
            rrb.Vertical(
                rrb.Spatial3DView(origin="/world", name="ASTERISK on the ladder [m]"),
                rrb.Tabs(
                    rrb.TimeSeriesView(origin="/support/s_z", name="s_z per leg"),
                    rrb.TimeSeriesView(origin="/support/s_x", name="s_x per leg"),
                    rrb.TimeSeriesView(
                        origin="/joints", name="joints: measured vs commanded [deg]"
                    ),
                    rrb.TimeSeriesView(origin="/forces", name="hook force: true vs estimated [N]"),
                    rrb.TimeSeriesView(origin="/gait", name="climb: gait phase and leg roles"),
                ),
                rrb.TextLogView(origin="/events", name="phases and events"),
            ),
            column_shares=[1, 1],
        ),
        collapse_panels=True,
    )


def build_recording(
    paths: Sequence[str | Path],
    logs: Sequence[Log],
    start_s: float | None = None,
    end_s: float | None = None,
) -> tuple[rr.RecordingStream, rrb.Blueprint]:
    """A recording with every run of ``logs`` (not yet saved or shown)."""
    rec = rr.RecordingStream("asterisk-logs")
    runs = run_names(paths)
    if logs:
        model = _model(logs[0])
        rec.log(
            "/world/rungs",
            rr.LineStrips3D(_rungs(logs[0], model), radii=model.ladder.rung_diameter_m / 2),
            static=True,
        )
    try:
        for run, log in zip(runs, logs, strict=True):
            _send_run(rec, run, log, start_s, end_s)
    finally:
        _CACHE.clear()
        _POSES.clear()
    return rec, blueprint(runs)
