"""What replay reads from a log, as arrays (:func:`replay.replay.load_inputs` makes it)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import FloatArray
from asterisk_logs.log.load import Log

__all__ = ["ReplayInputs"]


@dataclass(frozen=True)
class ReplayInputs:
    """What replay needs from a log, as arrays (T ticks with a controller state)."""

    log: Log
    model: RobotModel
    q: FloatArray  # (T, 6, 3) measured joint angles of those ticks
    values: FloatArray  # (T, STATE_SIZE) logged state buffers
    e_zsum: FloatArray
    z_ref: FloatArray
    d_move: FloatArray
    tick: np.ndarray
    log_time_ns: np.ndarray
    controller_ref: str
    params: dict[str, float]
    #: (T, 18) the commands step() returned on those ticks (/joint_commands/requested), or
    #: None for a log without that channel.
    q_requested: FloatArray | None = None
