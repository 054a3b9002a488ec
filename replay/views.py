"""Rerun views of logs: Fig. 8-10 traces, support flags, joints, forces, the robot in 3D.

Everything is sent column-wise (``rr.send_columns``) on two timelines, ``time`` (duration since
the start of each log) and ``tick``. Several logs overlay: each is a *run* named after its file,
under the same figure entities (``/fig8/<run>/leg0`` ...). Series are named ``<run> leg i`` with one
colour per leg in every view. The blueprint titles the views after the paper's figures.

Each view is one entry of :data:`VIEWS`: where it sits in the blueprint, its title, and the one
function that sends a run's data to it (:class:`~replay.view_data.RunData`); the blueprint is
built from the table. A new view is one function and one entry.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from asterisk_logs.analysis.forces import foot_forces
from asterisk_logs.kinematics import kinematics
from asterisk_logs.log.encode import ERROR, INFO, WARN
from asterisk_logs.log.load import Log
from replay.gait_views import send_gait
from replay.view_data import (
    LEG_COLORS,
    MM,
    RunData,
    clear_caches,
    run_names,
    rungs,
    series,
    world_points,
)

__all__ = [
    "LEG_COLORS",
    "MM",
    "VIEWS",
    "RunData",
    "View",
    "blueprint",
    "build_recording",
    "run_names",
    "series",
]

#: Length of 1 N of force in the 3D view [m].
FORCE_SCALE = 0.004
#: Length of a supporting-direction arrow [m].
SUPPORT_LENGTH = 0.05
#: rcl_interfaces/Log levels -> Rerun's text log levels.
LEVELS = {10: "DEBUG", INFO: "INFO", WARN: "WARN", ERROR: "ERROR", 50: "CRITICAL"}


def _per_leg(data: RunData, entity: str, column: str, scale: float = 1.0) -> None:
    """One series per leg of a state column: ``/<entity>/<run>/leg<i>``."""
    for i in range(6):
        leg = f"leg{i}"
        values = data.state[f"{column}/{leg}"] * scale
        series(
            data.rec,
            f"/{entity}/{data.run}/{leg}",
            f"{data.run} leg {i}",
            LEG_COLORS[i],
            data.idx,
            values,
        )


def send_fig8(data: RunData) -> None:
    """Fig. 8: force margin f_m [mm]."""
    _per_leg(data, "fig8", "f_m", MM)


def send_fig9(data: RunData) -> None:
    """Fig. 9: position error E [mm]."""
    _per_leg(data, "fig9", "e_norm", MM)


def send_fig10(data: RunData) -> None:
    """Fig. 10: position error e_z [mm]."""
    _per_leg(data, "fig10", "e_z", MM)


def send_s_z(data: RunData) -> None:
    """Vertical support flags s_z."""
    _per_leg(data, "support/s_z", "s_z")


def send_s_x(data: RunData) -> None:
    """Horizontal support flags s_x."""
    _per_leg(data, "support/s_x", "s_x")


def send_joints(data: RunData) -> None:
    """Every joint, measured and commanded [deg]."""
    joints, jidx = data.joints, data.jidx
    cmds = data.frame("/joint_commands") if "/joint_commands" in data.log.topics else None
    for i in range(6):
        for k in (1, 2, 3):
            name = f"leg{i}/j{k}"
            path = f"/joints/{data.run}/{name}"
            label = f"{data.run} leg {i} J{k}"
            measured = np.degrees(joints[f"position/{name}"])
            series(data.rec, f"{path}/measured", label, LEG_COLORS[i], jidx, measured)
            if cmds is not None:
                commanded = np.degrees(cmds[f"position/{name}"].reindex(joints.index))
                series(
                    data.rec,
                    f"{path}/commanded",
                    f"{label} commanded",
                    LEG_COLORS[i],
                    jidx,
                    commanded,
                )


def _send(data: RunData, entity: str, idx: list[rr.TimeColumn], columns: Any) -> None:
    rr.send_columns(f"/world/{data.run}/{entity}", indexes=idx, columns=columns, recording=data.rec)


def send_robot(data: RunData) -> None:
    """The robot in 3D [m]: legs, body, feet measured and commanded, supporting directions."""
    kin = kinematics(data.model)
    joints, jidx = data.joints, data.jidx
    q = joints[[f"position/leg{i}/j{j}" for i in range(6) for j in (1, 2, 3)]].to_numpy()
    q = q.reshape(-1, 6, 3)
    pos, rot = data.body_pose(joints.index.to_numpy())
    chain = world_points(pos, rot, kin.joint_positions(q))  # (T, 6, 4, 3)
    j1 = chain[:, :, 0]
    n = len(q)
    colors = np.tile(LEG_COLORS, (n, 1))
    strips = chain.reshape(-1, 4, 3).astype(np.float32)  # one ndarray: rerun's fast path
    _send(
        data, "legs", jidx, rr.LineStrips3D.columns(strips=strips, colors=colors).partition([6] * n)
    )
    body = np.concatenate([j1, j1[:, :1]], axis=1).astype(np.float32)
    _send(data, "body", jidx, rr.LineStrips3D.columns(strips=body).partition([1] * n))
    feet = chain[:, :, 3].reshape(-1, 3)
    _send(
        data,
        "feet/actual",
        jidx,
        rr.Points3D.columns(positions=feet, colors=colors).partition([6] * n),
    )
    ns = len(data.state)
    commanded = data.to_world(data.legs("p_d")).reshape(-1, 3)
    _send(
        data,
        "feet/commanded",
        data.idx,
        rr.Points3D.columns(positions=commanded, radii=np.full(6 * ns, 0.006)).partition([6] * ns),
    )
    s_d = np.zeros((ns, 6, 3))
    s_d[..., 0::2] = data.legs("s_d", "xz")
    _, srot = data.state_pose
    arrows = rr.Arrows3D.columns(
        origins=data.to_world(data.legs("p")).reshape(-1, 3),
        vectors=np.einsum("tij,tkj->tki", srot, s_d).reshape(-1, 3) * SUPPORT_LENGTH,
        colors=np.tile(LEG_COLORS, (ns, 1)),
    )
    _send(data, "supporting_direction", data.idx, arrows.partition([6] * ns))


def send_forces(data: RunData) -> None:
    """True hook forces (simulator truth) beside the estimate from the servo position errors
    [N], and the true forces as arrows in 3D."""
    if "/sim/contact_forces" not in data.log.topics:
        return
    from sim.servo import ServoModel  # noqa: PLC0415

    state, model = data.state, data.model
    contact = data.frame("/sim/contact_forces").reindex(state.index)
    joints = data.frame("/joint_states", windowed=False).reindex(state.index)
    has_cmds = "/joint_commands" in data.log.topics
    cmds = data.frame("/joint_commands", windowed=False).reindex(state.index) if has_cmds else None
    names = [f"leg{i}/j{j}" for i in range(6) for j in (1, 2, 3)]
    q = joints[[f"position/{n}" for n in names]].to_numpy().reshape(-1, 6, 3)
    est = np.full((len(q), 6, 3), np.nan)
    if cmds is not None and len(q) > 1:
        goal = cmds[[f"position/{n}" for n in names]].to_numpy().reshape(-1, 6, 3)
        servo = ServoModel(model.stall_torque_nm)
        tau = np.clip(servo.kp * (goal[:-1] - q[1:]), -servo.stall_torque_nm, servo.stall_torque_nm)
        f, ok = foot_forces(model, q[1:], tau)
        est[1:] = np.where(ok[..., None], f, np.nan)
    _, rot = data.state_pose
    force = contact[[f"force_{a}/leg{i}" for i in range(6) for a in "xyz"]].to_numpy()
    true_body = np.einsum("tji,tlj->tli", rot, force.reshape(-1, 6, 3))
    for i in range(6):
        path, label = f"/forces/{data.run}/leg{i}", f"{data.run} leg {i}"
        color = LEG_COLORS[i]
        series(data.rec, f"{path}/true_z", f"{label} true F_z", color, data.idx, true_body[:, i, 2])
        series(
            data.rec, f"{path}/estimate_z", f"{label} estimated F_z", color, data.idx, est[:, i, 2]
        )
    n = len(state)
    arrows = rr.Arrows3D.columns(
        origins=data.to_world(data.legs("p")).reshape(-1, 3),
        vectors=force.reshape(-1, 3) * FORCE_SCALE,
        colors=np.tile(LEG_COLORS, (n, 1)),
    )
    _send(data, "forces", data.idx, arrows.partition([6] * n))


def send_gait_view(data: RunData) -> None:
    """A climb: the gait's phase, each leg's role, each swing's path in 3D."""
    send_gait(
        data.rec, data.run, data.log, data.state, data.idx, data.to_world, np.asarray(LEG_COLORS)
    )


def send_events(data: RunData) -> None:
    """/events as a text log, at the level each was recorded with."""
    if "/events" not in data.log.topics:
        return
    ev = data.frame("/events")
    if not len(ev):
        return
    levels = [LEVELS.get(int(v), "INFO") for v in ev["level"]] if "level" in ev else None
    rr.send_columns(
        f"/events/{data.run}",
        indexes=[rr.TimeColumn("time", duration=ev["time_s"].to_numpy())],
        columns=rr.TextLog.columns(text=list(ev["msg"]), level=levels or ["INFO"] * len(ev)),
        recording=data.rec,
    )


@dataclass(frozen=True)
class View:
    """One view: its entity root, title, kind, place in the blueprint and its sender.

    ``place``: ``figures`` (the left column), ``main`` (top right), ``tabs`` (the tabs under
    it) or ``log`` (bottom right)."""

    origin: str
    title: str
    kind: Callable[..., rrb.View]
    place: str
    send: Callable[[RunData], None]


#: Every view, in blueprint order (append a View to add one).
VIEWS: list[View] = [
    View("/fig8", "Fig. 8: force margin f_m [mm]", rrb.TimeSeriesView, "figures", send_fig8),
    View("/fig9", "Fig. 9: position error E [mm]", rrb.TimeSeriesView, "figures", send_fig9),
    View("/fig10", "Fig. 10: position error e_z [mm]", rrb.TimeSeriesView, "figures", send_fig10),
    View("/world", "ASTERISK on the ladder [m]", rrb.Spatial3DView, "main", send_robot),
    View("/support/s_z", "s_z per leg", rrb.TimeSeriesView, "tabs", send_s_z),
    View("/support/s_x", "s_x per leg", rrb.TimeSeriesView, "tabs", send_s_x),
    View("/joints", "joints: measured vs commanded [deg]", rrb.TimeSeriesView, "tabs", send_joints),
    View("/forces", "hook force: true vs estimated [N]", rrb.TimeSeriesView, "tabs", send_forces),
    View("/gait", "climb: gait phase and leg roles", rrb.TimeSeriesView, "tabs", send_gait_view),
    View("/events", "phases and events", rrb.TextLogView, "log", send_events),
]


def blueprint(runs: Sequence[str]) -> rrb.Blueprint:
    """Views titled for the paper's figures, laid out from :data:`VIEWS`."""

    def views(place: str) -> list[rrb.View]:
        return [v.kind(origin=v.origin, name=v.title) for v in VIEWS if v.place == place]

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(*views("figures")),
            rrb.Vertical(*views("main"), rrb.Tabs(*views("tabs")), *views("log")),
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
    try:
        if logs:
            first = RunData(rec, runs[0], logs[0], start_s, end_s)
            radius = first.model.ladder.rung_diameter_m / 2
            rec.log(
                "/world/rungs",
                rr.LineStrips3D(rungs(logs[0], first.model), radii=radius),
                static=True,
            )
        for run, log in zip(runs, logs, strict=True):
            data = RunData(rec, run, log, start_s, end_s)
            for view in VIEWS:
                view.send(data)
    finally:
        clear_caches()
    return rec, blueprint(runs)
