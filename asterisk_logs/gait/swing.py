"""Leg transfer (paper III-B phases 2-4, III-C): where the next rung is, and the swing path.

Everything is in the body frame, in the leg's vertical plane (x towards the ladder, z up): a leg
at the ladder posture keeps its foot at y = the y of its J1, so a swing is a path in (x, z).

**The ladder from proprioception.** A seated hook's centre is on its rung's axis, and the rungs
are parallel lines ``l`` apart, so the measured feet of the seated legs locate every rung in the
body frame, including the one a swinging leg goes to (:func:`locate_ladder`). This follows the
body's offset, pitch, yaw and sag as the other legs carry the load.

**Swing path.** A seated hook leaves its rung through its open side: the foot moves ``clearance``
along its supporting direction s_d (the closed side of the U, paper IV-B), then passes the
rungs at ``side_clearance`` in front of (x < d) or behind (x > d) the rung plane, crossing the
plane only half-way between rungs, and ends ``clearance`` along the target posture's s_d from
the next rung, from where it approaches the rung against s_d until the hook seats.
"""

from __future__ import annotations

import functools
import itertools
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from asterisk_logs.kinematics import FloatArray

__all__ = ["PASS_OVER_M", "LadderEstimate", "locate_ladder", "sample_path", "swing_waypoints"]

Point = tuple[float, float]


@dataclass(frozen=True)
class LadderEstimate:
    """The ladder in the body frame: rung k at lateral position y has its axis at
    x = x0 + x_y·y + x_k·k·l, z = z0 + z_y·y + z_k·k·l [m] (k = 0: the reference rung).

    ``x_y``/``z_y``: the body's yaw and roll against the rungs; (``x_k``, ``z_k``): the unit
    direction of the ladder (its pitch).
    """

    x0: float
    x_y: float
    x_k: float
    z0: float
    z_y: float
    z_k: float
    spacing: float

    def at(self, rung: int, y: float) -> Point:
        """(x, z) of rung ``rung``'s axis at lateral position ``y`` [m]."""
        kl = rung * self.spacing
        return (self.x0 + self.x_y * y + self.x_k * kl, self.z0 + self.z_y * y + self.z_k * kl)


#: How well one entry locates its rung [m] (the U's play), and the spread of the body's tilts
#: against the ladder expected without data [1] (0.05: 3 deg): the prior that keeps the tilts
#: near their expected values (``tilt``) where the seated hooks do not determine them.
_ENTRY_SD = 0.0025
_TILT_SD = 0.05


#: Residual [m] beyond which a hook's entry counts less (weight (3 mm / residual)^2, five
#: rounds): a hook that has slid in its U, or sits beside its rung, must not pull the others.
_ROBUST_M = 0.003
_ROUNDS = 5


def locate_ladder(
    seated: Sequence[tuple[float, float, float, int, float, float, float, float]],
    spacing: float,
    tilt: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> LadderEstimate:
    """The ladder from the seated hooks, by robust weighted least squares.

    Each entry: the hook centre (x, y, z), its rung index, a unit direction (u_x, u_z) in the
    leg plane, the expected offset of the rung's axis from the hook centre along it, and the
    weight of that. A hook that holds a rung in its U pins the rung across the U (along the
    tibia) to within the U's play, whatever its load; along the U (its supporting direction)
    only when the load presses the rung onto the U's base, one play out. The caller gives one
    entry per direction. The rungs are parallel and ``spacing`` apart, so the entries locate
    every rung at once (the body's offset, yaw, roll and pitch against the ladder); a prior
    keeps the tilts within 3 deg of ``tilt`` (yaw x_y, pitch x_k, roll z_y; default: the body
    square to the ladder) where the entries leave them open. Entries that disagree with the
    rest by more than 3 mm are down-weighted (weight (3 mm / residual)^2, five rounds).
    """
    if not seated:
        raise ValueError("locating the ladder needs at least one seated hook")
    # The gait asks again for the ladder of the same hooks (several moves in one tick, and
    # ticks on which no reading changes): the same entries, to the bit, give the same fit.
    return _fit(np.array(seated, dtype=np.float64).tobytes(), spacing, tilt)


@functools.lru_cache(maxsize=16)
def _fit(entries: bytes, spacing: float, tilt: tuple[float, float, float]) -> LadderEstimate:
    """:func:`locate_ladder` on its entries, the rows of an (n, 8) float64 array's bytes."""
    table: FloatArray = np.frombuffer(entries, dtype=np.float64).reshape(-1, 8)
    x, y, z, rung, ux, uz, offset, w0 = table.T
    kl = rung * spacing
    proj = ux * x + uz * z
    proj += offset
    # Prior: each tilt at ``tilt`` +- _TILT_SD, against entries good to _ENTRY_SD (a
    # pseudo-observation per tilt, weighted by the ratio of the two).
    ridge = _ENTRY_SD / _TILT_SD
    reg = ridge * np.array([[0, 1, 0, 0, 0], [0, 0, 1, 0, 0], [0, 0, 0, 0, 1]], float)
    # u·rung = ux (x0 + x_y y + x_k kl) + uz (z0 + z_y y + z_k kl)
    a = np.column_stack((ux, ux * y, ux * kl, uz, uz * y))
    n = len(table)
    lhs = np.empty((n + 3, 5))
    lhs[n:] = reg
    rhs = np.zeros(n + 3)
    rhs[n:] = ridge * np.array(tilt)
    z_k = 1.0
    pull = uz * z_k * kl  # the rungs' rise along u, at this z_k
    w = w0.copy()
    last = b""  # (the first round always runs)
    for _ in range(_ROUNDS):
        # A round on the last round's weights and z_k, to the bit, would repeat it: done.
        inputs = w.tobytes() + struct.pack("d", z_k)
        if inputs == last:
            break
        last = inputs
        sw = np.sqrt(w)
        np.multiply(a, sw[:, None], out=lhs[:n])
        np.multiply(proj - pull, sw, out=rhs[:n])
        sol = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
        z_k = math.sqrt(max(1.0 - float(sol[2]) ** 2, 0.0))
        pull = uz * z_k * kl
        r = np.abs(a @ sol + pull - proj)
        w = w0 * np.minimum(1.0, (_ROBUST_M / np.maximum(r, 1e-12)) ** 2)
    x0, x_y, x_k, z0, z_y = (float(v) for v in sol)
    return LadderEstimate(x0, x_y, x_k, z0, z_y, z_k, spacing)


#: Height above or below a rung's axis at which a hook passes it sideways [m]: the prongs reach
#: 15 mm from the hook's centre, the rung 6.35 mm from its axis, 6 mm to spare.
PASS_OVER_M = 0.028


def swing_waypoints(  # noqa: PLR0917 (one geometric problem)
    exit_point: Point,
    approach: Point,
    rungs: tuple[Point, Point],
    z_between: float,
    side_clearance: float,
    free_side: float = 0.0,
) -> list[Point]:
    """Corner points of the swing from the hook's ``exit_point`` to its ``approach`` point.

    Both points lie clear of their rungs (the hook has left through its open side, or waits to
    enter it). ``rungs``: (x, z) of the old and of the next rung's axis (the rung plane in the
    body frame leans when the body pitches); ``z_between`` a height between the two rungs
    where the path may cross the rung plane. A point beside its rung (in front, x < rung, or
    behind) stays on that side; a point above or below its rung first moves on away from it to
    28 mm (the prongs reach 15 mm out of the hook's centre, the rung 6 mm), then passes on
    ``free_side`` (+1 behind, -1 in front; 0: the other end's side, the front if both are
    free). Vertical moves pass the rungs ``side_clearance`` clear. Returns [exit_point, ...,
    approach].
    """
    ex, ap = exit_point, approach
    (x_old, z_old), (x_new, _) = rungs

    def side_of(p: Point, x_rung: float) -> float:
        off = p[0] - x_rung
        return 0.0 if abs(off) < 0.5 * side_clearance else math.copysign(1.0, off)

    def passing_x(p: Point, side: float, xs: tuple[float, ...]) -> float:
        if side > 0:
            return max(p[0], max(xs) + side_clearance)
        return min(p[0], min(xs) - side_clearance)

    sa, sb = side_of(ex, x_old), side_of(ap, x_new)
    ta = sa or free_side or sb or -1.0
    tb = sb or free_side or ta
    # One vertical pass goes by both rungs; crossing between them, each pass by one.
    both = (x_old, x_new)
    xa = passing_x(ex, ta, both if ta == tb else (x_old,))
    xb = passing_x(ap, tb, both if ta == tb else (x_new,))
    pts = [ex]
    z_a = ex[1]
    over = PASS_OVER_M
    if not sa and abs(ex[1] - z_old) < over:  # above or below it: away first
        z_a = z_old + math.copysign(over, ex[1] - z_old)
        pts.append((ex[0], z_a))
    pts.append((xa, z_a))
    if ta != tb:  # cross the rung plane half-way between the rungs
        pts += [(xa, z_between), (xb, z_between)]
    pts += [(xb, ap[1]), ap]
    out = [pts[0]]
    for p in pts[1:]:
        if math.dist(p, out[-1]) > 1e-9:
            out.append(p)
    return out


def sample_path(points: Sequence[Point], step: float) -> list[Point]:
    """Points along the polyline ``points`` at most ``step`` apart, ending on the last point."""
    if step <= 0:
        raise ValueError("step must be positive")
    out = [points[0]]
    for a, b in itertools.pairwise(points):
        n = max(1, math.ceil(math.dist(a, b) / step))
        out += [
            (a[0] + (b[0] - a[0]) * j / n, a[1] + (b[1] - a[1]) * j / n) for j in range(1, n + 1)
        ]
    return out
