"""Parameters of the proposed method (paper IV-D, and the readings the paper leaves open),
each with its unit and source."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

from asterisk_logs.controllers.base import ControllerParams, param
from asterisk_logs.errors import ParameterError

__all__ = [
    "GAIN_RANGE",
    "HORIZONTAL_U",
    "R_RANGE_M",
    "SWITCH",
    "X_FALLBACK_TIE",
    "ProposedParams",
    "j1_hold_param",
]

_PAPER = "paper IV-D"
#: A gain per sample corrects that fraction of an error each sample: above 1 it overshoots.
GAIN_RANGE = (0.0, 1.0)
#: r, the maximum permissible foot error: 1 mm (noise) to 100 mm (beyond a hook's U) [m].
R_RANGE_M = (0.001, 0.100)
#: An on/off parameter (1 on, 0 off).
SWITCH = (0.0, 1.0)
#: b1, b2 are thresholds on s_dz, the z part of a unit supporting direction.
_DIRECTION = (-1.0, 1.0)


def j1_hold_param() -> Any:
    """The ``j1_hold`` field of both controllers' parameters
    (:attr:`asterisk_logs.controllers.footspace.FootSpaceController.holds_j1`)."""
    return param(
        1.0,
        "1",
        "paper IV-A (the body moves up by the second and the third joints only): 1 = each "
        "leg's J1 holds the angle it had when the controller took over and the feet move in "
        "those leg planes (their y follows); 0 = the foot's y is held too (free 3-D IK), "
        "which a foot a few mm beside the J1 axis of leg 0 or 3 turns by up to 90 deg as the "
        "rung passes that joint's height (docs/gait.md)",
        SWITCH,
    )


#: x_fallback: legs whose s_dx·sign(f_x) is within this of their group's best also support x.
X_FALLBACK_TIE = 0.05
#: x_follow: a U is horizontal (x along it) where |s_dx| is at least this (within 60 deg of
#: horizontal, as the gait's hold law).
HORIZONTAL_U = 0.5


@dataclass(frozen=True)
class ProposedParams(ControllerParams):
    """Parameters of the proposed method (gains are per sample, dimensionless)."""

    K1x: float = param(0.1, "1", _PAPER, GAIN_RANGE)
    K1z: float = param(0.1, "1", _PAPER, GAIN_RANGE)
    K2x: float = param(0.5, "1", _PAPER, GAIN_RANGE)
    K2z: float = param(0.5, "1", _PAPER, GAIN_RANGE)
    K3x: float = param(0.1, "1", _PAPER, GAIN_RANGE)
    K3z: float = param(0.1, "1", _PAPER, GAIN_RANGE)
    r: float = param(0.020, "m", _PAPER + " (r = 20 mm, maximum permissible foot error)", R_RANGE_M)
    b1: float = param(
        0.5,
        "1",
        "chosen: s_z = 1 once the supporting direction is 30 deg or more above horizontal, so a "
        "vertical load keeps >= 30 deg from the edge of the 180 deg range (Fig. 5/6)",
        _DIRECTION,
    )
    b2: float = param(
        -0.2,
        "1",
        "chosen: a hook still carries the rung force of eqs. (1)-(4) (20-73 deg from vertical) "
        "while its supporting direction is up to 20 deg below horizontal (s_dz >= -0.35); "
        "-0.2 keeps 9 deg of that margin and with the calibrated geometry reproduces IV-D: legs "
        "1-5 support at the start, 2 and 4 drop out and 0 joins 42-47 % into the lift (paper: "
        "5-7 s), 1, 3, 5 support throughout. b2 = 0 drops 3 early and 1, 5 late "
        "(docs/simulation.md)",
        _DIRECTION,
    )
    x_fallback: float = param(
        1.0,
        "1",
        "ours, not in the paper: 1 = a rung group in which no leg passes the s_x sign test gets "
        "s_x = 1 on its best-aligned leg(s) (s_dx within 0.05 of the best), so eq. (9) has a "
        "p_ave_x and the group an x anchor (III-D.2: the upper two legs carry F1); 0 = the rule "
        "as printed",
        SWITCH,
    )

    x_limit: float = param(
        1.0,
        "1",
        "ours, reading r as the paper defines it (the maximum permissible foot error): 1 = eq. "
        "(8) moves a command no farther than r from its foot (an error already beyond r does not "
        "grow); a foot the rung holds off d would otherwise wind its command up without bound "
        "(leg 3 at the end of a 340 mm lift: 100 mm, its servos at stall); 0 = eq. (8) as printed",
        SWITCH,
    )

    d_ramp: float = param(
        200.0,
        "samples",
        "ours, not in the paper: eq. (8) aims each foot at its x at the controller's first "
        "sample plus this fraction of the way to d: (samples since) / d_ramp, up to 1; 200 = "
        "IV-D's still samples, in which the forces converge on the spot (the climbing gait's "
        "still_ticks, also 200: change them together). At the second lift of a 340 mm climb "
        "with d_ramp = 0 the x-supporting feet sat 11 mm short of d (leg 0) and 7 mm past it "
        "(leg 3), and d "
        "from the first sample lurched the body 26 mm towards the ladder, sliding legs 2 and 4 "
        "off the lower rung (docs/gait.md); 0 = d from the first sample, as printed",
        (0.0, 10_000.0),
    )
    x_follow: float = param(
        1.0,
        "1",
        "ours, reading IV-C's 'bringing the foot position close to the average position of the "
        "supporting leg' for hooks: 1 = eq. (9) for a foot whose U is horizontal (|s_dx| >= 0.5: "
        "x runs along the U) aims at its x at the start moved by the supporting legs' mean x "
        "displacement since, not at their mean x. Hooks on one rung hold it at different x (each "
        "U's centre lies on the other side of the rung from its base, and a yawed body shifts "
        "them by y tan(yaw)): 9 mm between legs 2 and 3 at 340 mm, which the printed average "
        "slides along leg 2's U towards its mouth. A vertical U (x across it) keeps the printed "
        "average: the displacement there pressed hooks onto a prong at 245-255 mm; 0 = as printed",
        SWITCH,
    )

    j1_hold: float = j1_hold_param()

    #: Logs recorded before ``x_limit``, ``d_ramp``, ``x_follow`` and ``j1_hold`` existed ran
    #: eqs. (8)/(9) as printed and the free 3-D IK.
    legacy: ClassVar[dict[str, float]] = {
        "x_limit": 0.0,
        "d_ramp": 0.0,
        "x_follow": 0.0,
        "j1_hold": 0.0,
    }

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.b1 > self.b2:
            raise ParameterError(f"b1 = {self.b1} is not above b2 = {self.b2}", "make b1 > b2")
        if not self.r > 0:
            raise ParameterError(f"r = {self.r} m", "give r > 0 (paper: 0.020 m)")
        if self.x_fallback not in (0.0, 1.0):
            raise ParameterError(f"x_fallback = {self.x_fallback}", "give 1 (on) or 0 (off)")
        if self.x_limit not in (0.0, 1.0):
            raise ParameterError(f"x_limit = {self.x_limit}", "give 1 (on) or 0 (off)")
        if self.x_follow not in (0.0, 1.0):
            raise ParameterError(f"x_follow = {self.x_follow}", "give 1 (on) or 0 (off)")
        if self.j1_hold not in (0.0, 1.0):
            raise ParameterError(f"j1_hold = {self.j1_hold}", "give 1 (on) or 0 (off)")
        if not (self.d_ramp >= 0 and math.isfinite(self.d_ramp)):
            raise ParameterError(
                f"d_ramp = {self.d_ramp} samples", "give 0 (d at once) or more (default 200)"
            )
