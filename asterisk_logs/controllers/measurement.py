"""What a foot-space controller's update works on: one tick's measurement, the update it
returns (arrays, or floats on the fused path), and the elementwise helpers both paths share."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from asterisk_logs.kinematics import BoolArray, FloatArray

__all__ = ["Measurement", "TickUpdate", "Update", "force_margin_eq5", "leg_sum"]


def force_margin_eq5(s_z: FloatArray, e_x: FloatArray, r_sq: FloatArray | float) -> FloatArray:
    """Eq. (5): f_m = s_z √(r² − e_x²), 0 once |e_x| reaches r (elementwise, any shape)."""
    f_m = np.multiply(e_x, e_x)
    np.subtract(r_sq, f_m, out=f_m)
    np.maximum(f_m, 0.0, out=f_m)
    np.sqrt(f_m, out=f_m)
    f_m *= s_z
    return f_m


@dataclass(frozen=True, eq=False, slots=True)
class Measurement:
    """One tick's measured quantities (body frame, per leg (6,) component arrays) [m].

    ``e_x``, ``e_z``: the paper's position errors, commanded minus measured (p_d - p).
    """

    p_x: FloatArray
    p_y: FloatArray
    p_z: FloatArray
    e_x: FloatArray
    e_z: FloatArray
    s_d: FloatArray
    p_dx: FloatArray
    p_dz: FloatArray
    #: The controller's memory of its start: each foot's measured x at the first step after
    #: :meth:`FootSpaceController.reset` [m] and the samples since (scalar, or (T,) for T ticks).
    #: None: no start is known, and eqs. (8)/(9) run as printed (``d_ramp``, ``x_follow``).
    p_x0: FloatArray | None = None
    since_reset: FloatArray | float = math.inf


class TickUpdate(NamedTuple):
    """:class:`Update` as Python floats: (6,) lists, p_ave flat as [x_up, z_up, x_low, z_low]."""

    p_dx: list[float]
    p_dz: list[float]
    s_x: list[float]
    s_z: list[float]
    f_m: list[float]
    e_zsum: float
    p_ave: list[float]


@dataclass(frozen=True, eq=False, slots=True)
class Update:
    """New commanded foot positions and the internals that produced them."""

    p_dx: FloatArray
    p_dz: FloatArray
    s_x: FloatArray
    s_z: FloatArray
    f_m: FloatArray
    e_zsum: FloatArray | float
    p_ave: FloatArray


def leg_sum(values: FloatArray, where: BoolArray | None = None) -> FloatArray:
    """Sum over the last axis in order, ((v0 + v1) + v2) + ... (masked terms count as 0).

    Written out, not ``np.sum`` (pairwise) or ``math.fsum``: the step's float path adds in the
    same order, so the float, numpy and vectorised paths give the same bits.
    """
    if values.ndim == 1:  # one tick: the same sum on floats
        items = (
            values.tolist()
            if where is None
            else [x if w else 0.0 for x, w in zip(values.tolist(), where.tolist(), strict=True)]
        )
        return np.float64(sum(items[1:], items[0]))  # type: ignore[return-value]
    v = values if where is None else np.where(where, values, 0.0)
    total = v[..., 0]
    for i in range(1, v.shape[-1]):
        total = total + v[..., i]
    out: FloatArray = np.asarray(total)
    return out
