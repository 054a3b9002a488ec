"""The body lift of gait phase 5 (paper III-B): foot targets and postures while the body rises.

Reading of the gait (docs/gait.md; checked against Table I by `asterisk calibrate`): the upper legs
(5, 0, 1) hold the upper rung, the lower legs (2, 3, 4) the rung one spacing l below; every leg
works in a vertical plane perpendicular to the rungs (J1 at the ladder posture), its hook on the
rung plane x = d. While the body rises by l, the upper rung moves, relative to the body, from
``h + l`` down to ``h`` and the lower rung from ``h`` to ``h - l``, with h = the geometry's
``gait.upper_rung_end_height`` (the rung passes the body centre: paper III-C, Fig. 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from asterisk_logs.geometry import LOWER_LEGS, UPPER_LEGS, RobotModel
from asterisk_logs.kinematics import BoolArray, FloatArray, kinematics

__all__ = ["LOWER_LEGS", "UPPER_LEGS", "LiftPostures", "lift_postures", "lift_targets"]
_UPPER = np.array([leg in UPPER_LEGS for leg in range(6)])


def lift_targets(model: RobotModel, samples: int = 301) -> FloatArray:
    """Foot targets (samples, 6, 3) [m] in the body frame from the start to the end of a lift."""
    k = kinematics(model)
    spacing = model.ladder.rung_spacing_m
    h = model.upper_rung_end_height_m
    t = np.linspace(0.0, 1.0, samples)[:, None]
    z = np.where(_UPPER, h + spacing * (1.0 - t), h - spacing * t)
    x = np.full_like(z, model.ladder.body_distance_m)
    y = np.broadcast_to(k.j1_y, z.shape)
    return np.stack((x, y, z), axis=-1)


@dataclass(frozen=True)
class LiftPostures:
    """Joint angles along a lift, and whether each target was reached."""

    targets: FloatArray
    q: FloatArray
    reachable: BoolArray
    excess_m: FloatArray

    @property
    def all_reachable(self) -> bool:
        """Every leg reaches its rung at every sample."""
        return bool(self.reachable.all())


def lift_postures(model: RobotModel, samples: int = 301) -> LiftPostures:
    """Solve the inverse kinematics along the lift (J1 branch: the ladder posture)."""
    targets = lift_targets(model, samples)
    sol = kinematics(model).inverse(targets)
    return LiftPostures(targets=targets, q=sol.q, reachable=sol.reachable, excess_m=sol.excess_m)
