"""Joint torques needed to lift the body: paper III-D.2.

The serious case of the paper: the upper left and right legs (1, 5) share F1 evenly and the mid
lower leg (3) carries F2, for the whole lift. Torques are τ = Jᵀ F (the joints must hold the
rung's force on the foot); the maximum of |τ| over the lift is reported per α.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from asterisk_logs.analysis.forces import ladder_forces
from asterisk_logs.analysis.lift import lift_postures
from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import FloatArray, kinematics

__all__ = ["PAPER_TORQUE_KGFCM", "LiftTorques", "lift_torques"]

#: Paper III-D.2 maxima at α = 0.9 and α = 0.1 [kgf·cm].
PAPER_TORQUE_KGFCM: dict[str, tuple[float, float]] = {
    "upper_J2": (18.9, 8.4),
    "upper_J3": (15.7, 3.9),
    "mid_lower_J2": (19.1, 40.2),
    "mid_lower_J3": (11.4, 31.4),
}


@dataclass(frozen=True)
class LiftTorques:
    """Maximum |torque| over the lift [N·m] per α, for each joint of PAPER_TORQUE_KGFCM."""

    alpha: FloatArray
    max_nm: dict[str, FloatArray]
    reachable: bool


def lift_torques(model: RobotModel, alpha: FloatArray, samples: int = 301) -> LiftTorques:
    """Maximum J2/J3 torques of the upper side legs and the mid lower leg over the lift."""
    post = lift_postures(model, samples)
    jac = kinematics(model).jacobian(post.q)  # (samples, 6, 3, 3)
    forces = ladder_forces(
        model.weight_n, model.ladder.rung_spacing_m, model.ladder.body_distance_m, alpha
    )
    zeros = np.zeros_like(forces.alpha)
    f_upper = np.stack((forces.f_x1 / 2, zeros, forces.f_z1 / 2), axis=-1)  # (alpha, 3)
    f_lower = np.stack((forces.f_x2, zeros, forces.f_z2), axis=-1)
    # τ[alpha, sample, joint] = Σ_r J[sample, leg, r, joint] F[alpha, r]
    tau_upper = np.abs(np.einsum("srj,ar->asj", jac[:, 1], f_upper)).max(axis=1)
    tau_lower = np.abs(np.einsum("srj,ar->asj", jac[:, 3], f_lower)).max(axis=1)
    return LiftTorques(
        alpha=forces.alpha,
        max_nm={
            "upper_J2": tau_upper[:, 1],
            "upper_J3": tau_upper[:, 2],
            "mid_lower_J2": tau_lower[:, 1],
            "mid_lower_J3": tau_lower[:, 2],
        },
        reachable=post.all_reachable,
    )
