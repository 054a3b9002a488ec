"""Supporting angle ranges of the upper and lower feet during the lift: paper Tables I and II.

Each foot can take forces within 180° of its foot direction (paper Fig. 5): the half-plane on the
closed side of its hook. A direction is supportable by a group of three feet at one instant when
it lies in the half-plane of every foot of that group hooked from the same side (one-side hooking:
all three; alternate hooking: the two side legs together, or the mid leg). The tables give the
directions supportable at every instant of the lift. The paper does not say how it combined feet
hooked from opposite sides; this is our reading, and its distance from Table II is reported.
Angles are from +z, clockwise positive in the side view (paper III-D.1), in degrees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from asterisk_logs.analysis.lift import LOWER_LEGS, UPPER_LEGS, lift_postures
from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import BoolArray, FloatArray, kinematics

__all__ = ["PAPER_TABLE_I", "PAPER_TABLE_II", "SupportRange", "support_ranges"]

#: Paper Table I (one-side hooking): l [mm] -> ((upper from, to), (lower from, to)) [deg].
PAPER_TABLE_I: dict[int, tuple[tuple[float, float], tuple[float, float]]] = {
    250: ((2.2, 119.8), (-109.8, -2.3)),
    300: ((2.3, 88.5), (-86.7, -2.3)),
    340: ((2.3, 69.3), (-67.5, -2.3)),
}
#: Paper Table II (hooking from both sides alternately).
PAPER_TABLE_II: dict[int, tuple[tuple[float, float], tuple[float, float]]] = {
    250: ((2.2, 187.5), (-265.7, -2.3)),
    300: ((-1.7, 178.3), (-242.6, -2.3)),
    340: ((-0.5, 179.5), (-216.3, -2.3)),
}

_RESOLUTION_DEG = 0.05
_GRID = np.arange(-180.0, 180.0, _RESOLUTION_DEG)
#: Direction each group must carry (F1 up and towards the ladder, F2 up and away): used only to
#: write each range as one arc around it, as the paper does.
_GROUP_CENTRE_DEG = {"upper": 45.0, "lower": -45.0}


@dataclass(frozen=True)
class SupportRange:
    """An arc of force directions [deg]; ``None`` bounds mean the group has no common direction."""

    start_deg: float | None
    end_deg: float | None

    @property
    def width_deg(self) -> float:
        """Angular width of the arc [deg] (0 when empty)."""
        if self.start_deg is None or self.end_deg is None:
            return 0.0
        return self.end_deg - self.start_deg


def _half_plane(foot_deg: FloatArray, side: float) -> BoolArray:
    """(samples, grid) directions within the half-plane of feet with directions foot_deg."""
    rel = (_GRID[None, :] - foot_deg[:, None]) % 360.0
    inside: BoolArray = rel <= 180.0 if side > 0 else rel >= 180.0
    return np.asarray(inside | (rel == 0.0))


def _arc(mask: BoolArray, centre_deg: float) -> SupportRange:
    """The contiguous arc of ``mask`` (over _GRID) containing, or nearest to, centre_deg."""
    if not mask.any():
        return SupportRange(None, None)
    if mask.all():
        return SupportRange(centre_deg - 180.0, centre_deg + 180.0)
    n = mask.size
    start_idx = int(np.argmin(mask))  # a False cell: arcs never wrap past it
    rolled = np.roll(mask, -start_idx)
    edges = np.diff(np.concatenate(([0], rolled.astype(np.int8), [0])))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)
    best: tuple[float, float] | None = None
    best_dist = np.inf
    for s, e in zip(starts, ends, strict=True):
        lo = _GRID[(s + start_idx) % n]
        width = (e - s) * _RESOLUTION_DEG
        # Express the arc around the centre direction.
        lo = centre_deg + ((lo - centre_deg + 180.0) % 360.0) - 180.0
        if lo > centre_deg:
            lo -= 360.0
        hi = lo + width
        dist = (
            0.0
            if lo <= centre_deg <= hi
            else min(abs(lo - centre_deg), abs(hi - centre_deg - 360.0))
        )
        if dist < best_dist:
            best, best_dist = (lo, hi), dist
    assert best is not None
    return SupportRange(round(best[0], 2), round(best[1], 2))


def support_ranges(
    model: RobotModel, both_sides: bool, samples: int = 301
) -> dict[str, SupportRange]:
    """Directions the upper and lower feet can always support during the lift of ``model``."""
    post = lift_postures(model, samples)
    k = kinematics(model)
    s = k.supporting_direction(post.q)
    # Foot direction line in the side view = supporting direction turned back by 90°.
    sides = k.hook_sides if both_sides else np.ones(6)
    foot_deg = np.degrees(np.arctan2(-s[..., 1] * k.hook_sides, s[..., 0] * k.hook_sides))
    out: dict[str, SupportRange] = {}
    for group, legs in (("upper", UPPER_LEGS), ("lower", LOWER_LEGS)):
        union = np.zeros((samples, _GRID.size), dtype=bool)
        for side in (1.0, -1.0):
            members = [leg for leg in legs if sides[leg] == side]
            if not members:
                continue
            common = np.ones_like(union)
            for leg in members:
                common &= _half_plane(foot_deg[:, leg], side)
            union |= common
        out[group] = _arc(np.asarray(union.all(axis=0)), _GROUP_CENTRE_DEG[group])
    return out
