"""The body's yaw against the ladder turned back by the holding legs (``pose_yaw``,
docs/gait.md#holding).

While a side leg is off its rung the body turns about the vertical, by up to 12 deg (the
hooks that hold it are then all on one side of it, or in its middle). A U that opens up or
down then lies turned against its rung, and at 10-12 deg both its plates bind the rung: the
hook is caught when it leaves (J1 turns a U about the body's normal only, and cannot undo
a yaw). In the body frame the rungs run along x = x0 + x_y y (the ladder estimate's yaw
x_y); turning the body back by delta moves every hook that stays on its rung by -delta y in
x, so the holding legs' commands move that way, a share of the turn per sample.
"""

from __future__ import annotations

from collections.abc import Sequence

from asterisk_logs.geometry import N_LEGS
from asterisk_logs.legmath import Flat
from asterisk_logs.phases import LegRole

__all__ = ["SIDE_Y_M", "turn_foot", "yaw_seen"]

#: Least |y| of a hook that tells the body's yaw [m]: legs 0 and 3 sit at y = 0, the side
#: legs 52-70 mm out.
SIDE_Y_M = 0.02


def yaw_seen(role: Sequence[LegRole], feet: Flat, loaded: Sequence[bool]) -> bool:
    """Whether the ladder estimate sees the body's yaw: ``loaded`` holding hooks on both
    sides (with hooks on one side only, the estimate's prior keeps the yaw near 0)."""
    sides = {
        feet[3 * leg + 1] > 0
        for leg in range(N_LEGS)
        if role[leg] == LegRole.STANCE and loaded[leg] and abs(feet[3 * leg + 1]) > SIDE_Y_M
    }
    return len(sides) == 2


def turn_foot(p_d: Flat, leg: int, s_d: tuple[float, float], dx: float) -> None:
    """Move ``leg``'s commanded foot (in place) by ``dx`` [m] in x: across its U either way
    (a prong pushes the rung), along it only towards the U's base (away, the hook would
    slide off its rung)."""
    sx, sz = s_d
    along = min(dx * sx, 0.0)
    across = -dx * sz
    i = 3 * leg
    p_d[i] += along * sx - across * sz
    p_d[i + 2] += along * sz + across * sx
