"""One control tick of the leg kinematics on Python floats (the controllers' step path).

A controller step works on one tick of six legs. numpy's per-call overhead (about 1 µs) makes
the vectorised functions of :mod:`asterisk_logs.kinematics` cost more than the arithmetic, so
:class:`TickKinematics` evaluates the same formulas with :mod:`math` on flat ``list``s, leg-major
as ``array.ravel().tolist()`` gives them: joint angles and positions 18 values
(leg 0 x y z, leg 1 ...), supporting directions 12 (leg 0 s_dx s_dz, ...). The
vectorised functions are the reference: the tests hold these to them (they agree to the last
bits of sin/cos/atan2/acos, where libm and numpy may round differently, and of the angle
wrapping; lengths are written as sqrt(x² + y²), not hypot, so they round the same).

Inputs must be finite (the controllers check it); ``math`` raises ``ValueError`` on inf.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from math import acos, atan2, cos, pi, sin, sqrt

__all__ = [
    "NORM_EPS",
    "ON_AXIS_M",
    "RANGE_TOL_RAD",
    "Flat",
    "LegChain",
    "TickKinematics",
    "all_finite",
    "error_magnitudes",
]

#: One tick of a per-leg quantity, leg-major (module docstring).
Flat = list[float]
_TWO_PI = 2.0 * pi
#: Tolerances shared with the vectorised functions (kinematics.py imports them from here).
#: A target closer than this to the J1 axis keeps the reference q1 [m].
ON_AXIS_M = 1e-9
#: Joint-range tolerance of the IK's in_range flag: FK/IK round-off at a limit [rad].
RANGE_TOL_RAD = 1e-12
#: A side-view foot direction shorter than this has no supporting direction [1].
NORM_EPS = 1e-12


@dataclass(frozen=True)
class LegChain:
    """The six legs' kinematic constants as floats: per leg the mount angle φ [rad], the J1
    position (y, z) [m] and the hook side (±1); the link lengths [m], the elbow sign and the
    joint ranges (J1, J2, J3) [rad]. ``Kinematics`` builds it from a RobotModel."""

    phi: Sequence[float]
    j1_y: Sequence[float]
    j1_z: Sequence[float]
    hook_sides: Sequence[float]
    q_min: Sequence[float]
    q_max: Sequence[float]
    l1: float
    l2: float
    l3: float
    elbow: float


class TickKinematics:
    """Forward and inverse kinematics of one tick (6 legs) on floats, for one LegChain."""

    __slots__ = (
        "_c3_den",
        "_c3_num",
        "_elbow",
        "_hi",
        "_l1",
        "_l2",
        "_l3",
        "_legs",
        "_lo",
        "_tol_hi",
        "_tol_lo",
    )

    def __init__(self, k: LegChain) -> None:
        self._legs = tuple(
            zip(
                (float(v) for v in k.phi),
                (float(v) for v in k.j1_y),
                (float(v) for v in k.j1_z),
                (float(v) for v in k.hook_sides),
                strict=True,
            )
        )
        self._lo = tuple(float(v) for v in k.q_min)
        self._hi = tuple(float(v) for v in k.q_max)
        self._tol_lo = tuple(v - RANGE_TOL_RAD for v in self._lo)
        self._tol_hi = tuple(v + RANGE_TOL_RAD for v in self._hi)
        self._l1, self._l2, self._l3 = k.l1, k.l2, k.l3
        self._elbow = k.elbow
        self._c3_num = (k.l2 * k.l2, k.l3 * k.l3)
        self._c3_den = 2.0 * k.l2 * k.l3

    def forward(self, q: Flat, support: bool = True) -> tuple[Flat, Flat]:
        """Foot positions (18: x y z per leg) [m] and supporting directions (12: s_dx s_dz;
        empty without ``support``)."""
        return self._forward(self._legs, q, support)

    def feet(self, q: Flat) -> Flat:
        """Foot positions (18) [m] only."""
        return self._forward(self._legs, q, False)[0]

    def foot(self, leg: int, q: Flat) -> Flat:
        """Foot position (3) [m] of one leg from the 18 angles."""
        return self.leg_foot(leg, q[3 * leg : 3 * leg + 3])

    def leg_foot(self, leg: int, q: Flat) -> Flat:
        """Foot position (3) [m] of one leg from its 3 angles."""
        return self._forward(self._legs[leg : leg + 1], q, False)[0]

    def _forward(
        self, legs: tuple[tuple[float, float, float, float], ...], q: Flat, with_support: bool
    ) -> tuple[Flat, Flat]:
        """The forward kinematics of ``legs`` at their angles ``q`` (3 per leg)."""
        l1, l2, l3 = self._l1, self._l2, self._l3
        feet: Flat = []
        support: Flat = []
        sin_, cos_, sqrt_, eps = sin, cos, sqrt, NORM_EPS  # locals in the hot loop
        for (phi, j1_y, j1_z, side), q1, q2, q3 in zip(
            legs, q[0::3], q[1::3], q[2::3], strict=True
        ):
            psi = phi + q1
            sp, cp = sin_(psi), cos_(psi)
            q23 = q2 + q3
            s23, c23 = sin_(q23), cos_(q23)
            a = l1 + l2 * cos_(q2) + l3 * c23
            feet += (l2 * sin_(q2) + l3 * s23, j1_y + a * sp, j1_z + a * cp)
            if with_support:
                fx = -s23
                fz = -c23 * cp
                norm = sqrt_(fx * fx + fz * fz)
                scale = side / (norm if norm > eps else 1.0)
                support += (fz * scale, -fx * scale)
        return feet, support

    def plane_y(self, leg: int, q1: float, z: float) -> float:
        """The y [m] of the point at height ``z`` [m] in the plane of the leg with J1 at ``q1``
        [rad]: the planar inverse keeps only a target's component in that plane, so a target
        off it would land at another height."""
        phi, j1_y, j1_z, _ = self._legs[leg]
        return j1_y + (z - j1_z) * math.tan(phi + q1)

    def j1_along(self, leg: int, slope: float, q1_ref: float) -> float:
        """The J1 angle [rad] nearest ``q1_ref`` that turns the leg's J2 and J3 axes (and the
        hook's U with them) along the line dz/dy = ``slope`` of the body plane."""
        phi = self._legs[leg][0]
        psi = -math.atan(slope)  # the axes run along (cos psi, -sin psi) in (y, z)
        return psi + round((phi + q1_ref - psi) / math.pi) * math.pi - phi

    def inverse(self, targets: Flat, q1_ref: Flat, planar: bool = False) -> tuple[Flat, Flat]:
        """Clamped joint angles (18) for foot targets (18), and per leg reachable (6: 1.0/0.0).

        Branch choice, reach and range handling as ``Kinematics.inverse`` (its docstring);
        ``planar``: J1 held at ``q1_ref``, the targets taken in those leg planes.
        """
        return self._inverse(self._legs, targets, q1_ref, planar)

    def leg_inverse(
        self, leg: int, target: Flat, q1_ref: float, planar: bool = False
    ) -> tuple[Flat, bool]:
        """:meth:`inverse` of one leg: its clamped angles (3) for its foot target (3), and
        whether it reaches it (the same bits as that leg's part of :meth:`inverse`)."""
        q, ok = self._inverse(self._legs[leg : leg + 1], target, [q1_ref], planar)
        return q, ok[0] == 1.0

    def leg_support(self, leg: int, q: Flat) -> tuple[float, float]:
        """Supporting direction (s_dx, s_dz) of one leg at its angles ``q`` (3)."""
        support = self._forward(self._legs[leg : leg + 1], q, True)[1]
        return support[0], support[1]

    def _inverse(
        self,
        legs: tuple[tuple[float, float, float, float], ...],
        targets: Flat,
        q1_ref: Flat,
        planar: bool,
    ) -> tuple[Flat, Flat]:
        """The inverse kinematics of ``legs`` for their targets (3 per leg)."""
        l1, l2, l3 = self._l1, self._l2, self._l3
        l2_sq, l3_sq = self._c3_num
        den = self._c3_den
        elbow = self._elbow
        lo1, lo2, lo3 = self._lo
        hi1, hi2, hi3 = self._hi
        # Inside the range = within RANGE_TOL_RAD of it, as Kinematics.inverse.
        tlo1, tlo2, tlo3 = self._tol_lo
        thi1, thi2, thi3 = self._tol_hi
        out: Flat = []
        reachable: Flat = []
        # Locals, not globals, in the hot loop.
        half_turn, turn, quarter_turn, on_axis = pi, _TWO_PI, 0.5 * pi, ON_AXIS_M
        sqrt_, atan2_, acos_ = sqrt, atan2, acos
        # Wrapping to [-π, π) and clamping written out inline: this loop is a third of a step.
        for (phi, j1_y, j1_z, _), px, py, pz, ref in zip(
            legs, targets[0::3], targets[1::3], targets[2::3], q1_ref, strict=True
        ):
            dy = py - j1_y
            dz = pz - j1_z
            if planar:  # J1 held at ref: the target's component in that leg plane
                psi = phi + ref
                q1, a = ref, dy * sin(psi) + dz * cos(psi) - l1
            else:
                rho = sqrt_(dy * dy + dz * dz)
                q1 = (atan2_(dy, dz) - phi + half_turn) % turn - half_turn
                # The other branch q1 + π is nearer to ref iff q1 is more than π/2 from it.
                if rho < on_axis:
                    q1, a = ref, rho - l1
                elif abs((q1 - ref + half_turn) % turn - half_turn) > quarter_turn:
                    q1, a = (q1 + half_turn + half_turn) % turn - half_turn, -rho - l1
                else:
                    a = rho - l1
            c3 = (a * a + px * px - l2_sq - l3_sq) / den
            in_reach = -1.0 <= c3 <= 1.0
            if not in_reach:
                c3 = -1.0 if c3 < -1.0 else 1.0
            q3 = elbow * acos_(c3)
            s3 = elbow * sqrt_(1.0 - c3 * c3)  # sin q3
            q2 = (atan2_(px, a) - atan2_(l3 * s3, l2 + l3 * c3) + half_turn) % turn - half_turn
            out += (
                lo1 if q1 < lo1 else (hi1 if q1 > hi1 else q1),
                lo2 if q2 < lo2 else (hi2 if q2 > hi2 else q2),
                lo3 if q3 < lo3 else (hi3 if q3 > hi3 else q3),
            )
            reachable.append(
                1.0
                if in_reach and tlo1 <= q1 <= thi1 and tlo2 <= q2 <= thi2 and tlo3 <= q3 <= thi3
                else 0.0
            )
        return out, reachable


def all_finite(values: Flat) -> bool:
    """True if every value is finite (their sum is: NaN and inf propagate through it; values
    near 1e308, whose sum overflows, count as not finite)."""
    return math.isfinite(sum(values))


def error_magnitudes(e: Flat) -> list[float]:
    """Per leg, the position error E = sqrt(e_x^2 + e_z^2) of the 18 errors ``e`` [m], written
    out (not hypot) so that the vectorised numpy path gives the same bits."""
    return [math.sqrt(x * x + z * z) for x, z in zip(e[0::3], e[2::3], strict=True)]
