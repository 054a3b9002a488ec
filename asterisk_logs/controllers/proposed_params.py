"""Parameters of the proposed method (paper IV-D, and the readings the paper leaves open),
each with its unit and source."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

from asterisk_logs.controllers.base import ControllerParams, param, switch
from asterisk_logs.errors import ParameterError

__all__ = [
    "GAIN_RANGE",
    "HORIZONTAL_U",
    "R_RANGE_M",
    "SWITCH",
    "X_FALLBACK_TIE",
    "ProposedParams",
    "j1_hold_param",
    "start_ramp_param",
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
    return switch(True, "paper IV-A: docs/controllers.md#j1_hold")


def start_ramp_param() -> Any:
    """The ``start_ramp`` field of both controllers' parameters
    (:attr:`asterisk_logs.controllers.footspace.FootSpaceController.start_ramp`): 50 samples,
    calibrated against the paper's experiment; 0 (a step) is what logs before it ran."""
    return param(50.0, "samples", "calibrated: docs/controllers.md#start_ramp", (0.0, 10_000.0))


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
    b1: float = param(0.5, "1", "chosen: docs/controllers.md#b1", _DIRECTION)
    b2: float = param(-0.2, "1", "chosen: docs/controllers.md#b2", _DIRECTION)
    x_fallback: bool = switch(True, "ours: docs/controllers.md#x_fallback")
    x_limit: bool = switch(True, "ours: docs/controllers.md#x_limit")

    d_ramp: float = param(200.0, "samples", "ours: docs/controllers.md#d_ramp", (0.0, 10_000.0))
    x_follow: bool = switch(True, "ours: docs/controllers.md#x_follow")
    j1_hold: bool = j1_hold_param()
    start_ramp: float = start_ramp_param()

    #: Logs recorded before ``x_limit``, ``d_ramp``, ``x_follow``, ``j1_hold`` and
    #: ``start_ramp`` existed ran eqs. (8)/(9) as printed, the free 3-D IK and a step start.
    legacy: ClassVar[dict[str, float]] = {
        "x_limit": 0.0,
        "d_ramp": 0.0,
        "x_follow": 0.0,
        "j1_hold": 0.0,
        "start_ramp": 0.0,
    }

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.b1 > self.b2:
            raise ParameterError(f"b1 = {self.b1} is not above b2 = {self.b2}", "make b1 > b2")
        if not self.r > 0:
            raise ParameterError(f"r = {self.r} m", "give r > 0 (paper: 0.020 m)")
        if not (self.d_ramp >= 0 and math.isfinite(self.d_ramp)):
            raise ParameterError(
                f"d_ramp = {self.d_ramp} samples", "give 0 (d at once) or more (default 200)"
            )
