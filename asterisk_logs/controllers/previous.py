"""The earlier three-leg method the paper compares with: equations (10), (11) with (8).

The upper left and right legs (1, 5) and the mid lower leg (3) support the robot; leg 3 follows
the reference p̂_dz3 (the ideal position of the mid lower foot, moving at the reference speed);
legs 1 and 5 follow eq. (11) as printed: K3 times leg 3's tracking error p̂_dz3 - p_z3. The
other legs are kept from pressing on the rungs (paper IV-E.1): they follow the body motion with
zero position error (gain K_free).

The text around eq. (11) reads as if the term were leg 3's position error e_z3 = p_dz3 - p_z3:
the upper legs are controlled "to cause the same error ... as the position error of the mid
lower leg multiplied by a ratio which determines how much force the upper legs support", K3 is
"the ratio of forces which each leg supports", and in Fig. 10 "the three position errors changed
equally". With the printed term the tracking error vanishes whenever leg 3 has caught up with
its reference, and leg 3 then carries the robot alone, which is what Fig. 10's magnitudes show
(docs/paper.md). ``previous-text`` (:class:`TextReadingController`) is the text's reading
(``balance_load = 1``): legs 1 and 5 hold K3·e_z3 and share the load.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from asterisk_logs.controllers.base import ControllerParams, param, switch
from asterisk_logs.controllers.footspace import (
    FootSpaceController,
    Measurement,
    Update,
    force_margin_eq5,
    leg_sum,
)
from asterisk_logs.controllers.proposed_params import (
    GAIN_RANGE,
    R_RANGE_M,
    j1_hold_param,
    start_ramp_param,
)
from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import FloatArray
from asterisk_logs.lift import PREVIOUS_SPEED_M_S

__all__ = ["PreviousParams", "PreviousTextParams", "TextReadingController", "ThreeLegController"]

_PAPER = "paper IV-E.2"
#: Supporting legs of the previous method: upper left, mid lower, upper right.
SUPPORT_LEGS = (1, 3, 5)
REFERENCE_LEG = 3
#: K3, the upper legs' load over the lower leg's: 0 (leg 3 alone) to 5 (paper: 1.2).
LOAD_RATIO_RANGE = (0.0, 5.0)


@dataclass(frozen=True)
class PreviousParams(ControllerParams):
    """Parameters of the previous method (gains per sample, dimensionless)."""

    K1: float = param(0.1, "1", _PAPER, GAIN_RANGE)
    K2: float = param(0.1, "1", _PAPER, GAIN_RANGE)
    K3: float = param(
        1.2, "1", _PAPER + " (ratio of upper-leg to lower-leg load)", LOAD_RATIO_RANGE
    )
    K1x: float = param(0.1, "1", "paper IV-E.1 (x by eq. (8)); value of IV-D", GAIN_RANGE)
    K_free: float = param(0.5, "1", "ours: docs/controllers.md#k_free", GAIN_RANGE)
    r: float = param(0.020, "m", "paper IV-D; only for the f_m record of eq. (5)", R_RANGE_M)
    balance_load: bool = switch(False, "eq. (11) as printed: docs/controllers.md#balance_load")

    j1_hold: bool = j1_hold_param()
    start_ramp: float = start_ramp_param()

    #: Logs recorded before ``balance_load``, ``j1_hold`` and ``start_ramp`` existed ran the
    #: printed term, the free 3-D IK and a step start.
    legacy: ClassVar[dict[str, float]] = {"balance_load": 0.0, "j1_hold": 0.0, "start_ramp": 0.0}


class ThreeLegController(FootSpaceController):
    """Previous method: fixed supporting legs 1, 3, 5 balanced on the mid lower leg's error."""

    name: ClassVar[str] = "previous"
    params_type: ClassVar[type[PreviousParams]] = PreviousParams
    #: Paper IV-E.2: the reference position moves at 0.067 m/s.
    lift_speed_m_s: ClassVar[float | None] = PREVIOUS_SPEED_M_S

    def __init__(self, model: RobotModel, params: PreviousParams | None = None) -> None:
        super().__init__(model, params or self.params_type())
        self.p: PreviousParams = self._params  # type: ignore[assignment]
        self.support = np.zeros(6)
        self.support[list(SUPPORT_LEGS)] = 1.0

    def initial_reference(self, p: FloatArray) -> float:
        """p̂_dz3 starts at the measured height of the mid lower foot."""
        return float(p[REFERENCE_LEG, 2])

    def update(
        self, m: Measurement, d_move: FloatArray | float, z_ref: FloatArray | float
    ) -> Update:
        """Eqs. (10), (11) in z, (8) in x for legs 1, 3, 5; zero-error following for 0, 2, 4.

        One tick, or many (every array with the same leading dims).
        """
        p = self.p
        move = np.asarray(d_move)[..., None]
        track = np.asarray(z_ref) - m.p_z[..., REFERENCE_LEG]  # p̂_dz3 − p_z3
        p_dz = m.p_dz + move + p.K_free * (0.0 - m.e_z)
        p_dz[..., REFERENCE_LEG] = m.p_dz[..., REFERENCE_LEG] + p.K1 * track
        ref = m.e_z[..., REFERENCE_LEG] if p.balance_load else track
        for leg in (1, 5):
            p_dz[..., leg] = m.p_dz[..., leg] + p.K2 * (
                p.K3 * ref - (m.p_dz[..., leg] - m.p_z[..., leg])
            )
        on = self.support > 0
        p_dx = np.where(
            on,
            m.p_dx + p.K1x * (self.body_distance_m - m.p_x),
            m.p_dx + p.K_free * (0.0 - m.e_x),
        )
        support = np.broadcast_to(self.support, m.e_x.shape)
        f_m = force_margin_eq5(support, m.e_x, p.r * p.r)
        ave_x, _ = self.group_average(m.p_x, support)
        ave_z, _ = self.group_average(m.p_z, support)
        e_zsum = leg_sum(m.e_z, np.broadcast_to(on, m.e_z.shape))
        return Update(
            p_dx=p_dx,
            p_dz=p_dz,
            s_x=support.copy(),
            s_z=support.copy(),
            f_m=f_m,
            e_zsum=e_zsum,
            p_ave=np.stack((ave_x, ave_z), axis=-1),
        )


@dataclass(frozen=True)
class PreviousTextParams(PreviousParams):
    """The previous method's parameters with eq. (11) read as the text describes it."""

    balance_load: bool = switch(True, "paper IV-E.1's text: docs/controllers.md#balance_load")

    #: Logs of this variant always carry ``balance_load``.
    legacy: ClassVar[dict[str, float]] = {"j1_hold": 0.0, "start_ramp": 0.0}


class TextReadingController(ThreeLegController):
    """The previous method with legs 1 and 5 holding K3·e_z3, leg 3's load (the text of IV-E.1
    and Fig. 10's "the three position errors changed equally"), not the printed tracking error."""

    name: ClassVar[str] = "previous-text"
    params_type: ClassVar[type[PreviousParams]] = PreviousTextParams
