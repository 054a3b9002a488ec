"""Leg kinematics of ASTERISK, vectorised over any leading dimensions.

Frames and conventions
----------------------
Body frame B: origin at the body centre; x normal to the body plane, towards the ladder; z up along
the body plane (towards leg 0); y = z × x. In the side view used by the paper (x to the right,
z up), angles are measured from +z, positive clockwise (towards +x), as in paper III-D.1.

Leg i is mounted at angle φ_i from +z towards +y; J1 sits at ``body_radius · u(φ_i)`` with
u(ψ) = (0, sin ψ, cos ψ) and turns about x: the leg's azimuth is ψ = φ_i + q1. J2 sits ``coxa``
further along u(ψ). J2 and J3 turn about the axis perpendicular to u(ψ) in the body plane; with
q2 = q3 = 0 the leg is stretched radially, positive q2 lifts the femur towards +x (the ladder),
q3 is measured from the femur in the same sense. The foot point is the centre of the U-shaped
hook, ``tibia`` beyond J3::

    a = coxa + femur·cos q2 + tibia·cos(q2 + q3)      (along u(ψ), from J1)
    b = femur·sin q2 + tibia·sin(q2 + q3)             (along x)
    p = J1 + a·u(ψ) + b·x

Arrays: joint angles ``q`` have shape ``(..., 6, 3)`` (legs, joints J1–J3) in rad; positions have
shape ``(..., 6, 3)`` (legs, x y z) in m. Leading dimensions (ticks, samples) broadcast.

Inverse kinematics branch choice (continuous and documented)
------------------------------------------------------------
* J1: the leg plane through J1 and the target gives two azimuths, ψ and ψ + π (the second with the
  target "behind" J1 along u, i.e. a leg folded back over the body centre). The one whose q1 is
  nearer to a reference angle is taken: by default the ladder posture ``joints.ladder_q1``; a
  controller passes the measured q1, so the choice is continuous along a trajectory. When the
  target lies on the J1 axis, the reference q1 is kept.
* Planar (``planar=True``): J1 is held at the reference angle and the target is projected onto
  that leg plane; only J2 and J3 move the foot (paper IV-A: the lift uses the second and the
  third joints). The free 3-D solution is singular on the J1 axis: a target a few mm beside it
  turns J1 by up to 90° (the mid legs 0 and 3 pass their J1's height in every lift, with their
  feet at y = 0 only in an ideal world).
* J3: the knee branch is fixed for every leg by ``leg.elbow`` (q3 >= 0 for +1), so the solution is
  continuous everywhere inside the workspace; the branches meet only at the stretched boundary.
* A target out of reach is moved to the nearest point of the leg's reachable annulus in the leg
  plane, and joint angles outside the joint ranges are clamped; both are reported per leg in
  :class:`IKSolution` (``reachable``), never returned silently.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from asterisk_logs.errors import UnreachableError
from asterisk_logs.geometry import N_JOINTS, N_LEGS, RobotModel
from asterisk_logs.legmath import NORM_EPS, ON_AXIS_M, RANGE_TOL_RAD, LegChain, TickKinematics

__all__ = [
    "FloatArray",
    "IKSolution",
    "Kinematics",
    "kinematics",
    "side_angle_deg",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]

_TWO_PI = 2.0 * math.pi


def _wrap(angle: FloatArray) -> FloatArray:
    """Wrap angles to [-π, π)."""
    return np.asarray(_wrap_any(angle), dtype=np.float64)


def _wrap_any(angle: Any) -> Any:
    """Wrap angles to [-π, π), arrays or floats.

    x - 2π·floor((x + π) / 2π): a third of np.remainder's cost; it may differ from the float
    path's ``%`` (legmath) by an ulp of 2π.
    """
    shifted = angle + math.pi
    return shifted - _TWO_PI * np.floor(shifted / _TWO_PI) - math.pi


def _fk_terms(  # noqa: PLR0917 (flat formula arguments)
    psi: Any, q2: Any, q23: Any, l1: float, l2: float, l3: float
) -> tuple[Any, ...]:
    """FK terms: sin/cos of ψ, q2, q2+q3 and the in-plane coordinates a (along u(ψ)), b (x)."""
    sp, cp = np.sin(psi), np.cos(psi)
    s2, c2 = np.sin(q2), np.cos(q2)
    s23, c23 = np.sin(q23), np.cos(q23)
    a = l1 + l2 * c2 + l3 * c23
    b = l2 * s2 + l3 * s23
    return sp, cp, s2, c2, s23, c23, a, b


def _place(  # noqa: PLR0917 (flat formula arguments)
    sp: FloatArray, cp: FloatArray, a: FloatArray, b: FloatArray, j1_y: Any, j1_z: Any
) -> FloatArray:
    """Foot positions (..., 3) from the FK terms and the J1 positions of their legs."""
    p = np.empty((*a.shape, 3))
    p[..., 0] = b
    p[..., 1] = j1_y + a * sp
    p[..., 2] = j1_z + a * cp
    return p


def _supporting_terms(cp: Any, s23: Any, c23: Any, side: Any) -> tuple[Any, Any]:
    """(s_dx, s_dz): the side-view foot direction turned by 90° towards the hook's closed side."""
    fx = -s23
    fz = -c23 * cp
    norm = np.sqrt(fx * fx + fz * fz)  # = legmath bit for bit (np.hypot rounds differently)
    # A tibia along y (perpendicular to the side view) has no supporting direction there.
    scale = side / np.where(norm > NORM_EPS, norm, 1.0)
    return fz * scale, -fx * scale


def _ik_terms(  # noqa: PLR0917 (flat formula arguments)
    k: Kinematics,
    px: Any,
    py: Any,
    pz: Any,
    j1_y: Any,
    j1_z: Any,
    phi: Any,
    ref: Any,
    with_excess: bool = True,
    planar: bool = False,
) -> tuple[Any, ...]:
    """Unclamped (q1, q2, q3), in_reach and excess of one target per leg (module docstring)."""
    dy = py - j1_y
    dz = pz - j1_z
    if planar:  # J1 held at ref: the target's component in that leg plane
        psi = phi + ref
        q1 = ref + np.zeros_like(dy)
        a = dy * np.sin(psi) + dz * np.cos(psi) - k.l1
    else:
        rho = np.sqrt(dy * dy + dz * dz)
        q1a = _wrap_any(np.arctan2(dy, dz) - phi)
        # The other branch q1a + π is nearer to ref iff q1a is more than π/2 from it.
        use_b = abs(_wrap_any(q1a - ref)) > 0.5 * math.pi
        on_axis = rho < ON_AXIS_M
        q1 = np.where(on_axis, ref, np.where(use_b, _wrap_any(q1a + math.pi), q1a))
        a = np.where(np.logical_and(use_b, np.logical_not(on_axis)), -rho, rho) - k.l1
    b = px
    d2 = a * a + b * b
    c3 = (d2 - k.l2 * k.l2 - k.l3 * k.l3) / (2.0 * k.l2 * k.l3)
    in_reach = abs(c3) <= 1.0
    excess = None
    if with_excess:
        dist = np.sqrt(d2)
        excess = np.maximum(dist - k.reach_max, 0.0) + np.maximum(k.reach_min - dist, 0.0)
    c3 = np.minimum(np.maximum(c3, -1.0), 1.0)
    q3 = k.elbow * np.arccos(c3)
    s3 = k.elbow * np.sqrt(1.0 - c3 * c3)  # sin q3
    q2 = _wrap_any(np.arctan2(b, a) - np.arctan2(k.l3 * s3, k.l2 + k.l3 * c3))
    return q1, q2, q3, in_reach, excess


def side_angle_deg(x: FloatArray | float, z: FloatArray | float) -> FloatArray:
    """Angle of a side-view vector (x, z) from +z, clockwise positive, in degrees (III-D.1)."""
    return np.degrees(np.arctan2(x, z))


@dataclass(frozen=True)
class IKSolution:
    """Joint angles for foot targets, with what had to be changed to get them.

    ``q``: (..., 6, 3) rad, always finite and inside the joint ranges.
    ``in_reach``: (..., 6) the target lies in the leg's reachable annulus.
    ``in_range``: (..., 6) the exact solution was inside the joint ranges (no clamping).
    ``excess_m``: (..., 6) how far the target lies outside the reachable annulus [m] (0 inside).
    """

    q: FloatArray
    in_reach: BoolArray
    in_range: BoolArray
    excess_m: FloatArray

    @property
    def reachable(self) -> BoolArray:
        """(..., 6) the target is reached exactly: in reach and within joint ranges."""
        return np.asarray(self.in_reach & self.in_range)

    def raise_if_unreachable(self) -> None:
        """Raise :class:`UnreachableError` naming the first leg whose target was not reached."""
        bad = np.argwhere(~self.reachable)
        if bad.size:
            leg = int(bad[0][-1])
            reach = bool(self.in_reach[tuple(bad[0])])
            why = "outside the joint ranges" if reach else "out of reach"
            raise UnreachableError(
                f"foot target of leg {leg} is {why} ({len(bad)} target(s) in all)",
                "move the target closer to the leg or widen joints.minimum/maximum",
            )


class Kinematics:
    """Forward/inverse kinematics, Jacobian and foot directions for one RobotModel.

    Build it once (``kinematics(model)`` caches it) and call it on arrays of any leading shape.
    """

    def __init__(self, model: RobotModel) -> None:
        self.model = model
        phi = np.asarray(model.mount_angles_rad, dtype=np.float64)
        self.phi = phi
        self.j1_y = model.body_radius_m * np.sin(phi)
        self.j1_z = model.body_radius_m * np.cos(phi)
        self.l1 = model.coxa_m
        self.l2 = model.femur_m
        self.l3 = model.tibia_m
        self.elbow = float(model.elbow)
        self.hook_sides = np.asarray(model.hook_sides, dtype=np.float64)
        self.q_min = np.asarray(model.joint_min_rad, dtype=np.float64)
        self.q_max = np.asarray(model.joint_max_rad, dtype=np.float64)
        self.q1_ref = np.asarray(model.ladder_q1_rad, dtype=np.float64)
        # Reachable annulus of the two-link J2-J3 chain.
        self.reach_max = self.l2 + self.l3
        self.reach_min = abs(self.l2 - self.l3)
        self._q_lo = tuple(self.q_min.tolist())
        self._q_hi = tuple(self.q_max.tolist())
        #: The same formulas on floats for one control tick (asterisk_logs.legmath).
        self.tick = TickKinematics(
            LegChain(
                phi=phi.tolist(),
                j1_y=self.j1_y.tolist(),
                j1_z=self.j1_z.tolist(),
                hook_sides=self.hook_sides.tolist(),
                q_min=self.q_min.tolist(),
                q_max=self.q_max.tolist(),
                l1=self.l1,
                l2=self.l2,
                l3=self.l3,
                elbow=self.elbow,
            )
        )

    # ----------------------------------------------------------------- forward
    def _planar(self, q: FloatArray) -> tuple[FloatArray, ...]:
        """Shared terms of FK: sin/cos of ψ, q2, q2+q3 and the in-plane coordinates a, b."""
        q2 = q[..., 1]
        return _fk_terms(self.phi + q[..., 0], q2, q2 + q[..., 2], self.l1, self.l2, self.l3)

    def _foot(self, sp: FloatArray, cp: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
        """Foot positions (..., 6, 3) from the shared FK terms."""
        return _place(sp, cp, a, b, self.j1_y, self.j1_z)

    def forward(self, q: FloatArray) -> FloatArray:
        """Foot (hook centre) positions (..., 6, 3) [m] in the body frame for joint angles q."""
        sp, cp, _, _, _, _, a, b = self._planar(np.asarray(q, dtype=np.float64))
        return self._foot(sp, cp, a, b)

    def forward_legs(self, q: FloatArray, legs: IntArray) -> FloatArray:
        """Foot positions (N, 3) of single legs: joint angles ``q`` (N, 3) of legs ``legs`` (N,)."""
        q2 = q[:, 1]
        sp, cp, _, _, _, _, a, b = _fk_terms(
            self.phi[legs] + q[:, 0], q2, q2 + q[:, 2], self.l1, self.l2, self.l3
        )
        return _place(sp, cp, a, b, self.j1_y[legs], self.j1_z[legs])

    def joint_positions(self, q: FloatArray) -> FloatArray:
        """Positions of J1, J2, J3 and the foot, shape (..., 6, 4, 3) [m], for drawing the legs."""
        q = np.asarray(q, dtype=np.float64)
        sp, cp, s2, c2, _, _, a, b = self._planar(q)
        out = np.empty((*a.shape, 4, 3))
        radial: tuple[float | FloatArray, ...] = (0.0, self.l1, self.l1 + self.l2 * c2, a)
        normal: tuple[float | FloatArray, ...] = (0.0, 0.0, self.l2 * s2, b)
        for i, (r, n) in enumerate(zip(radial, normal, strict=True)):
            out[..., i, 0] = n
            out[..., i, 1] = self.j1_y + r * sp
            out[..., i, 2] = self.j1_z + r * cp
        return out

    def jacobian(self, q: FloatArray) -> FloatArray:
        """Foot Jacobian ∂p/∂q, shape (..., 6, 3, 3): rows x y z [m], columns J1 J2 J3 [rad]."""
        sp, cp, _, _, s23, c23, a, b = self._planar(np.asarray(q, dtype=np.float64))
        # ∂u/∂ψ = (0, cos ψ, -sin ψ); ∂(a, b)/∂q2 = (-b, a - coxa); ∂(a, b)/∂q3 = l3·(-s23, c23).
        a3 = -self.l3 * s23
        b3 = self.l3 * c23
        out = np.empty((*a.shape, 3, 3))
        out[..., 0, 0] = 0.0
        out[..., 1, 0] = a * cp
        out[..., 2, 0] = -a * sp
        out[..., 0, 1] = a - self.l1
        out[..., 1, 1] = -b * sp
        out[..., 2, 1] = -b * cp
        out[..., 0, 2] = b3
        out[..., 1, 2] = a3 * sp
        out[..., 2, 2] = a3 * cp
        return out

    def foot_direction(self, q: FloatArray) -> FloatArray:
        """Unit vectors (..., 6, 3) along the tibia, from the hook towards J3 (paper IV-B)."""
        sp, cp, _, _, s23, c23, _, _ = self._planar(np.asarray(q, dtype=np.float64))
        out = np.empty((*s23.shape, 3))
        np.negative(s23, out=out[..., 0])
        np.multiply(c23, sp, out=out[..., 1])
        np.multiply(c23, cp, out=out[..., 2])
        np.negative(out[..., 1:], out=out[..., 1:])
        return out

    def supporting_direction(self, q: FloatArray) -> FloatArray:
        """Supporting directions (..., 6, 2) as (s_dx, s_dz) unit vectors in the side view.

        The foot direction projected on the x–z plane (the plane perpendicular to the rungs),
        turned by 90° towards the closed side of the hook: clockwise for hook side +1.
        """
        _, cp, _, _, s23, c23, _, _ = self._planar(np.asarray(q, dtype=np.float64))
        return self._supporting(cp, s23, c23)

    def feet_and_supporting(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """:meth:`forward` and :meth:`supporting_direction` together, sharing the FK terms."""
        sp, cp, _, _, s23, c23, a, b = self._planar(np.asarray(q, dtype=np.float64))
        return self._foot(sp, cp, a, b), self._supporting(cp, s23, c23)

    def _supporting(self, cp: FloatArray, s23: FloatArray, c23: FloatArray) -> FloatArray:
        s_dx, s_dz = _supporting_terms(cp, s23, c23, self.hook_sides)
        out = np.empty((*np.shape(s_dx), 2))
        out[..., 0] = s_dx
        out[..., 1] = s_dz
        return out

    # ----------------------------------------------------------------- inverse
    def inverse(
        self,
        p: FloatArray,
        q1_ref: FloatArray | None = None,
        with_excess: bool = True,
        planar: bool = False,
    ) -> IKSolution:
        """Joint angles (..., 6, 3) placing the feet at ``p`` (..., 6, 3) [m].

        ``q1_ref`` (..., 6) picks the J1 branch (see the module docstring); default: the ladder
        posture. ``planar``: J1 stays at ``q1_ref`` and the target is taken in that leg plane.
        Out-of-reach targets and joint-range violations are clamped and flagged.
        ``with_excess=False`` skips the distance outside the workspace (``excess_m`` is 0).
        """
        p = np.asarray(p, dtype=np.float64)
        ref = self.q1_ref if q1_ref is None else np.asarray(q1_ref, dtype=np.float64)
        return self._inverse(p[..., 0], p[..., 1], p[..., 2], ref, with_excess, planar=planar)

    def _inverse(
        self,
        px: FloatArray,
        py: FloatArray,
        pz: FloatArray,
        ref: FloatArray,
        with_excess: bool = True,
        *,
        planar: bool = False,
    ) -> IKSolution:
        q1, q2, q3, in_reach, excess = _ik_terms(
            self, px, py, pz, self.j1_y, self.j1_z, self.phi, ref, with_excess, planar
        )
        q = np.stack((q1, q2, q3), axis=-1)
        clamped = np.minimum(np.maximum(q, self.q_min), self.q_max)
        # Closed ranges, with round-off of a posture exactly on a limit counted as inside.
        in_range = np.all(
            (q >= self.q_min - RANGE_TOL_RAD) & (q <= self.q_max + RANGE_TOL_RAD), axis=-1
        )
        return IKSolution(
            q=clamped,
            in_reach=np.asarray(in_reach),
            in_range=np.asarray(in_range),
            excess_m=np.asarray(excess if excess is not None else np.zeros_like(q1)),
        )

    def clamp(self, q: FloatArray) -> FloatArray:
        """Clamp joint angles (..., 6, 3) into the joint ranges."""
        return np.clip(np.asarray(q, dtype=np.float64), self.q_min, self.q_max)

    def within_limits(self, q: FloatArray) -> BoolArray:
        """(..., 6) every joint of the leg is inside its range."""
        q = np.asarray(q, dtype=np.float64)
        return np.asarray(np.all((q >= self.q_min) & (q <= self.q_max), axis=-1))


@functools.cache
def kinematics(model: RobotModel) -> Kinematics:
    """Return the (cached) Kinematics of a model."""
    return Kinematics(model)


def check_shape(q: FloatArray, name: str = "q") -> None:
    """Raise ValueError unless ``q`` ends in (6, 3)."""
    if q.shape[-2:] != (N_LEGS, N_JOINTS):
        raise ValueError(f"{name} must have shape (..., {N_LEGS}, {N_JOINTS}), got {q.shape}")
