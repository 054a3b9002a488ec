"""The paper's force-distribution controller: equations (5)–(9), flow of IV-C steps 1–9.

Each step is a method a subclass can override: :meth:`support_flags` (IV-B, Fig. 6),
:meth:`force_margin` (5), :meth:`load_sum` (step 5), :meth:`average_positions` (step 7),
:meth:`z_command` (6)/(7) and :meth:`x_command` (8)/(9).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from asterisk_logs.controllers.base import ControllerParams, param
from asterisk_logs.controllers.footspace import FootSpaceController, Measurement, Update
from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import FloatArray

__all__ = ["ForceDistributionController", "ProposedParams"]

_PAPER = "paper IV-D"


@dataclass(frozen=True)
class ProposedParams(ControllerParams):
    """Parameters of the proposed method (gains are per sample, dimensionless)."""

    K1x: float = param(0.1, "1", _PAPER)
    K1z: float = param(0.1, "1", _PAPER)
    K2x: float = param(0.5, "1", _PAPER)
    K2z: float = param(0.5, "1", _PAPER)
    K3x: float = param(0.1, "1", _PAPER)
    K3z: float = param(0.1, "1", _PAPER)
    r: float = param(0.020, "m", _PAPER + " (r = 20 mm, maximum permissible foot error)")
    b1: float = param(
        0.5, "1",
        "chosen: s_z = 1 once the supporting direction is 30 deg or more above horizontal, so a "
        "vertical load keeps >= 30 deg from the edge of the 180 deg range (Fig. 5/6)",
    )
    b2: float = param(
        0.0, "1",
        "chosen: s_z = 0 once the supporting direction points down, where the hook cannot push "
        "up at all; with the calibrated geometry this reproduces IV-D (legs 1-5 at the start, "
        "2 and 4 dropping out and 0 joining mid-lift)",
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        from asterisk_logs.errors import ParameterError

        if not self.b1 > self.b2:
            raise ParameterError(f"b1 = {self.b1} is not above b2 = {self.b2}", "make b1 > b2")
        if not self.r > 0:
            raise ParameterError(f"r = {self.r} m", "give r > 0 (paper: 0.020 m)")


class ForceDistributionController(FootSpaceController):
    """Proposed method: select supporting legs from foot directions, share load by force margin."""

    name: ClassVar[str] = "proposed"
    params_type: ClassVar[type[ProposedParams]] = ProposedParams

    def __init__(self, model: RobotModel, params: ProposedParams | None = None) -> None:
        super().__init__(model, params or ProposedParams())
        self.p: ProposedParams = self._params  # type: ignore[assignment]

    def support_flags(self, s_d: FloatArray) -> tuple[FloatArray, FloatArray]:
        """IV-B step 4: s_x = 1 where s_dx has the sign of the leg's rung force; s_z ramps (Fig. 6)."""
        s_x = (np.sign(s_d[:, 0]) == np.sign(self.f_x_leg)).astype(np.float64)
        p = self.p
        s_z = np.clip((s_d[:, 1] - p.b2) / (p.b1 - p.b2), 0.0, 1.0)
        return s_x, s_z

    def force_margin(self, s_z: FloatArray, e_x: FloatArray) -> FloatArray:
        """Eq. (5): f_m = s_z √(r² − e_x²), 0 once |e_x| reaches r."""
        r = self.p.r
        return s_z * np.sqrt(np.maximum(r * r - e_x * e_x, 0.0))

    def load_sum(self, e_z: FloatArray, s_z: FloatArray) -> float:
        """Step 5: e_zsum, the vertical load signal of the whole robot (all legs' e_z)."""
        return float(e_z.sum())

    def average_positions(
        self, m: Measurement, s_x: FloatArray, s_z: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Step 7: p_ave per rung group: x over legs with s_x = 1, z over legs with s_z > 0.

        Returns (p_ave (2, 2) as (x, z) of the upper and lower group, each leg's group p_ave_x,
        each leg's group p_ave_z).
        """
        ave_x, leg_x = self.group_average(m.p_x, s_x)
        ave_z, leg_z = self.group_average(m.p_z, s_z)
        return np.stack((ave_x, ave_z), axis=-1), leg_x, leg_z

    def z_command(
        self, m: Measurement, s_z: FloatArray, f_m: FloatArray, e_zsum: float,
        p_ave_z: FloatArray, d_move: float,
    ) -> FloatArray:
        """Eq. (6) for legs with s_z > 0, eq. (7) for the others."""
        p = self.p
        support = s_z > 0
        total = f_m[support].sum()
        if total > 0:
            share = f_m / total
        else:  # every supporting leg at its error limit: share the load equally
            share = support / max(int(support.sum()), 1)
        eq6 = m.p_dz + d_move + p.K1z * (share * e_zsum - m.e_z)
        eq7 = m.p_dz + d_move + p.K2z * (0.0 - m.e_z) + p.K3z * (p_ave_z - m.p_z)
        return np.where(support, eq6, eq7)

    def x_command(self, m: Measurement, s_x: FloatArray, p_ave_x: FloatArray) -> FloatArray:
        """Eq. (8) for legs with s_x = 1, eq. (9) for the others."""
        p = self.p
        eq8 = m.p_dx + p.K1x * (self.body_distance_m - m.p_x)
        eq9 = m.p_dx + p.K2x * (0.0 - m.e_x) + p.K3x * (p_ave_x - m.p_x)
        return np.where(s_x > 0, eq8, eq9)

    def update(self, m: Measurement, d_move: float, z_ref: float) -> Update:
        """IV-C steps 4–8."""
        s_x, s_z = self.support_flags(m.s_d)
        e_zsum = self.load_sum(m.e_z, s_z)
        f_m = self.force_margin(s_z, m.e_x)
        p_ave, p_ave_x, p_ave_z = self.average_positions(m, s_x, s_z)
        return Update(
            p_dx=self.x_command(m, s_x, p_ave_x),
            p_dz=self.z_command(m, s_z, f_m, e_zsum, p_ave_z, d_move),
            s_x=s_x,
            s_z=s_z,
            f_m=f_m,
            e_zsum=e_zsum,
            p_ave=p_ave,
        )
