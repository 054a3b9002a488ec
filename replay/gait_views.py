"""Rerun views of a climb: the gait's phase and each leg's role on the timeline, and the swing
paths of the feet in 3D (called by :mod:`replay.views` for logs with a ``gait`` record)."""

from __future__ import annotations

import json
from collections.abc import Callable

import numpy as np
import pandas as pd
import rerun as rr

from asterisk_logs.kinematics import FloatArray
from asterisk_logs.log.load import Log
from asterisk_logs.phases import LegRole

__all__ = ["send_gait"]

#: The role code of a leg holding its rung.
_STANCE = LegRole.STANCE


def send_gait(  # noqa: PLR0917 (one run's data)
    rec: rr.RecordingStream,
    run: str,
    log: Log,
    state: pd.DataFrame,
    idx: list[rr.TimeColumn],
    to_world: Callable[[FloatArray], FloatArray],
    colors: FloatArray,
) -> None:
    """Phase and roles as series, and every swing's commanded foot path as a 3D line.

    ``to_world`` maps body-frame points (T, 6, 3) of the state's ticks to the world frame.
    """
    gait = log.metadata.get("gait")
    if gait is None or "role/leg0" not in state:
        return
    phases = json.loads(log.metadata.get("run", {}).get("phases", "[]"))
    roles = json.loads(gait.get("roles", "[]"))
    phase = state["phase"]
    codes = phase.cat.codes.to_numpy() if hasattr(phase, "cat") else phase.to_numpy()
    rr.log(
        f"/gait/{run}/phase",
        rr.SeriesLines(
            names=f"{run} phase: " + ", ".join(f"{i} {p}" for i, p in enumerate(phases))
        ),
        static=True,
        recording=rec,
    )
    rr.send_columns(
        f"/gait/{run}/phase",
        indexes=idx,
        columns=rr.Scalars.columns(scalars=codes.astype(np.float64)),
        recording=rec,
    )
    role = state[[f"role/leg{i}" for i in range(6)]].to_numpy()
    legend = ", ".join(f"{i} {r}" for i, r in enumerate(roles))
    for i in range(6):
        path = f"/gait/{run}/role/leg{i}"
        rr.log(
            path,
            rr.SeriesLines(names=f"{run} leg {i} role ({legend})", colors=[colors[i]]),
            static=True,
            recording=rec,
        )
        rr.send_columns(
            path,
            indexes=idx,
            columns=rr.Scalars.columns(scalars=role[:, i].astype(np.float64)),
            recording=rec,
        )
    p_d = state[[f"p_d_{a}/leg{i}" for i in range(6) for a in "xyz"]].to_numpy()
    world = to_world(p_d.reshape(-1, 6, 3))
    for i in range(6):
        moving = role[:, i] != _STANCE
        edges = np.flatnonzero(np.diff(np.concatenate(([0], moving.astype(np.int8), [0]))))
        strips = [
            world[a:b, i].astype(np.float32) for a, b in zip(edges[::2], edges[1::2], strict=True)
        ]
        strips = [s for s in strips if len(s) > 1]
        if strips:
            rr.log(
                f"/world/{run}/swings/leg{i}",
                rr.LineStrips3D(strips, colors=[colors[i]], radii=0.002),
                static=True,
                recording=rec,
            )
