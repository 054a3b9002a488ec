"""Rung forces on the robot while it hangs on two rungs: paper equations (1)–(4).

Signed components in the body frame (x towards the ladder, z up): the upper rung pulls the upper
legs towards the ladder, the lower rung pushes the lower legs away, so f_x1 = +dMg/l and
f_x2 = -dMg/l; the paper's (1) ``f_x1 - f_x2 = 0`` is the same statement for magnitudes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from asterisk_logs.errors import AsteriskError
from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import FloatArray, kinematics, side_angle_deg

__all__ = [
    "PAPER_F1_DEG",
    "PAPER_F2_DEG",
    "SINGULAR_M",
    "LadderForces",
    "foot_forces",
    "horizontal_forces",
    "ladder_forces",
]

#: Smallest singular value [m] of a leg's Jacobian for a force estimate: nearer a singular
#: posture (a stretched leg) J^-T amplifies the torque's errors.
SINGULAR_M = 0.02

#: Paper III-D.1 for l = 300 mm, d = 100 mm, α from 0.9 to 0.1 [deg].
PAPER_F1_DEG = (20.3, 73.3)
PAPER_F2_DEG = (-73.3, -20.3)


@dataclass(frozen=True)
class LadderForces:
    """Forces of the upper (1) and lower (2) rung on the robot, for each α [N, deg]."""

    alpha: FloatArray
    f_x1: FloatArray
    f_z1: FloatArray
    f_x2: FloatArray
    f_z2: FloatArray

    @property
    def f1_deg(self) -> FloatArray:
        """Direction of F1 from +z, clockwise positive (towards the ladder) [deg]."""
        return side_angle_deg(self.f_x1, self.f_z1)

    @property
    def f2_deg(self) -> FloatArray:
        """Direction of F2 from +z, clockwise positive [deg]."""
        return side_angle_deg(self.f_x2, self.f_z2)


def horizontal_forces(
    weight_n: float, rung_spacing_m: float, body_distance_m: float
) -> tuple[float, float]:
    """(f_x1, f_x2) [N] from the moment balance (3) ``l f_x1 = d M g`` and (1)."""
    if rung_spacing_m <= 0:
        raise AsteriskError(f"rung spacing l is {rung_spacing_m} m", "give l > 0")
    f_x1 = body_distance_m * weight_n / rung_spacing_m
    return f_x1, -f_x1


def ladder_forces(
    weight_n: float, rung_spacing_m: float, body_distance_m: float, alpha: FloatArray | float
) -> LadderForces:
    """Solve (1)–(4) for each α, the share of the weight carried by the upper rung."""
    a = np.atleast_1d(np.asarray(alpha, dtype=np.float64))
    if not np.all((a >= 0) & (a <= 1)):  # also refuses NaN
        raise AsteriskError(f"alpha {a.tolist()} is outside [0, 1]", "give 0 <= alpha <= 1")
    f_x1, f_x2 = horizontal_forces(weight_n, rung_spacing_m, body_distance_m)
    return LadderForces(
        alpha=a,
        f_x1=np.full_like(a, f_x1),
        f_z1=a * weight_n,
        f_x2=np.full_like(a, f_x2),
        f_z2=(1.0 - a) * weight_n,
    )


def foot_forces(
    model: RobotModel, q: FloatArray, tau: FloatArray
) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """Foot forces f = -J^-T tau [N] (T, 6, 3) from joint angles ``q`` and servo torques
    ``tau`` (T, 6, 3) [rad, N·m], and per tick and leg (T, 6) whether the leg is at least
    :data:`SINGULAR_M` from a singular posture (where it is not, f is not to be trusted)."""
    jac = kinematics(model).jacobian(q)  # (T, 6, 3, 3)
    sigma_min = np.linalg.svd(jac, compute_uv=False)[..., -1]
    regular = sigma_min > SINGULAR_M
    jac_t = np.swapaxes(jac, -1, -2)
    safe = np.where(regular[..., None, None], jac_t, np.eye(3))
    f = np.asarray(-np.linalg.solve(safe, tau[..., None])[..., 0], dtype=np.float64)
    return f, regular
