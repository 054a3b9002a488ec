"""What a foot-space controller's update works on: one tick's measurement, the update it
returns (arrays, or floats on the fused path), and the elementwise helpers both paths share."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from asterisk_logs.kinematics import BoolArray, FloatArray

__all__ = [
    "Measurement",
    "TickUpdate",
    "Update",
    "force_margin_eq5",
    "leg_sum",
    "tick_measurement",
    "tick_update",
]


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


def tick_measurement(  # noqa: PLR0917 (one tick's measured values)
    feet: list[float],
    support: list[float],
    e: list[float],
    p_d: list[float],
    p_x0: list[float] | None,
    since_reset: float,
) -> Measurement:
    """One tick's flat lists (feet, errors and commands 18, supporting directions 12) as the
    (6,) arrays of a :class:`Measurement`."""
    p = np.array(feet).reshape(6, 3)
    err = np.array(e).reshape(6, 3)
    pd = np.array(p_d).reshape(6, 3)
    return Measurement(
        p_x=p[:, 0],
        p_y=p[:, 1],
        p_z=p[:, 2],
        e_x=err[:, 0],
        e_z=err[:, 2],
        s_d=np.array(support).reshape(6, 2),
        p_dx=pd[:, 0],
        p_dz=pd[:, 2],
        p_x0=np.array(p_x0) if p_x0 else None,
        since_reset=since_reset,
    )


def tick_update(u: Update) -> TickUpdate:
    """One tick's :class:`Update` as floats (an overridden method may return scalars: they
    broadcast to the six legs)."""

    def flat(values: object, n: int = 6) -> list[float]:
        out: list[float] = np.broadcast_to(np.asarray(values, dtype=np.float64), (n,)).tolist()
        return out

    return TickUpdate(
        p_dx=flat(u.p_dx),
        p_dz=flat(u.p_dz),
        s_x=flat(u.s_x),
        s_z=flat(u.s_z),
        f_m=flat(u.f_m),
        e_zsum=float(u.e_zsum),
        p_ave=flat(np.asarray(u.p_ave, dtype=np.float64).reshape(4), 4),
    )
