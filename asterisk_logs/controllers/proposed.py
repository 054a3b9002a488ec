"""The paper's force-distribution controller: equations (5)–(9), flow of IV-C steps 1–9.

Each step is a method a subclass can override: :meth:`support_flags` (IV-B, Fig. 6),
:meth:`force_margin` (5), :meth:`load_sum` (step 5), :meth:`average_positions` (step 7),
:meth:`z_command` (6)/(7) and :meth:`x_command` (8)/(9).
"""

from __future__ import annotations

import math
import operator
from typing import ClassVar

import numpy as np

from asterisk_logs.controllers.footspace import (
    FootSpaceController,
    Measurement,
    TickUpdate,
    Update,
    force_margin_eq5,
    leg_sum,
)
from asterisk_logs.controllers.proposed_params import HORIZONTAL_U, X_FALLBACK_TIE, ProposedParams
from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import FloatArray
from asterisk_logs.legmath import Flat

__all__ = ["ForceDistributionController", "ProposedParams"]

#: The step methods :meth:`ForceDistributionController.fused_update` transcribes: overriding
#: any of them makes the controller use them (numpy) instead.
STEP_METHODS = (
    "update",
    "support_flags",
    "force_margin",
    "load_sum",
    "average_positions",
    "z_command",
    "x_command",
    "group_average",
    "group_means",
)


class ForceDistributionController(FootSpaceController):
    """Proposed method: select supporting legs from foot directions, share load by force margin."""

    name: ClassVar[str] = "proposed"
    params_type: ClassVar[type[ProposedParams]] = ProposedParams

    def __init__(self, model: RobotModel, params: ProposedParams | None = None) -> None:
        super().__init__(model, params or ProposedParams())
        self.p: ProposedParams = self._params  # type: ignore[assignment]
        cls = type(self)
        self._transcribed = all(
            getattr(cls, n) is getattr(ForceDistributionController, n) for n in STEP_METHODS
        )
        self._sign_f = [(f > 0.0) - (f < 0.0) for f in self.f_x_leg.tolist()]
        self._group_index = [np.array(legs) for legs in self._group_legs]
        self._leg_groups = self._leg_group.tolist()

    @property
    def needs_start(self) -> bool:
        """``d_ramp`` and ``x_follow`` use the feet's x at the start."""
        return self.p.d_ramp > 0 or bool(self.p.x_follow)

    def support_flags(self, s_d: FloatArray) -> tuple[FloatArray, FloatArray]:
        """IV-B step 4: s_x = 1 where s_dx has the sign of the leg's rung force; s_z ramps (Fig. 6).

        Elementwise: ``s_d`` may have leading dimensions (..., 6, 2).
        """
        p = self.p
        s_x = (np.sign(s_d[..., 0]) == np.sign(self.f_x_leg)).astype(np.float64)
        if p.x_fallback:
            # A group with no x-supporting leg: its best-aligned legs support x (x_fallback).
            flat = s_x.reshape(-1, s_x.shape[-1])
            score = (s_d[..., 0] * np.sign(self.f_x_leg)).reshape(flat.shape)
            for legs in self._group_index:
                rows = np.flatnonzero(~flat[:, legs].any(axis=-1))  # usually few or none
                if rows.size:
                    sc = score[rows][:, legs]
                    pick = sc >= sc.max(axis=-1, keepdims=True) - X_FALLBACK_TIE
                    flat[rows[:, None], legs[None, :]] = np.where(pick, 1.0, 0.0)
        s_z = s_d[..., 1] - p.b2
        s_z /= p.b1 - p.b2
        np.maximum(s_z, 0.0, out=s_z)  # clip to [0, 1]
        np.minimum(s_z, 1.0, out=s_z)
        return s_x, s_z

    def force_margin(self, s_z: FloatArray, e_x: FloatArray) -> FloatArray:
        """Eq. (5): f_m = s_z √(r² − e_x²), 0 once |e_x| reaches r (elementwise, any shape)."""
        return force_margin_eq5(s_z, e_x, self.p.r * self.p.r)

    def load_sum(self, e_z: FloatArray, s_z: FloatArray) -> FloatArray:
        """Step 5: e_zsum, the vertical load signal of the whole robot (all legs' e_z)."""
        return leg_sum(e_z)

    def average_positions(
        self, m: Measurement, s_x: FloatArray, s_z: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Step 7: p_ave per rung group: x over legs with s_x = 1, z over legs with s_z > 0.

        Returns (p_ave (..., 2, 2) as (x, z) of the upper and lower group, each leg's group
        p_ave_x, each leg's group p_ave_z).
        """
        ave_x, leg_x = self.group_average(m.p_x, s_x)
        ave_z, leg_z = self.group_average(m.p_z, s_z)
        return np.stack((ave_x, ave_z), axis=-1), leg_x, leg_z

    def z_command(  # noqa: PLR0917 (public signature)
        self,
        m: Measurement,
        s_z: FloatArray,
        f_m: FloatArray,
        e_zsum: FloatArray | float,
        p_ave_z: FloatArray,
        d_move: FloatArray | float,
    ) -> FloatArray:
        """Eq. (6) for legs with s_z > 0, eq. (7) for the others (any leading dims)."""
        p = self.p
        support = s_z > 0.0
        total = leg_sum(f_m, support)[..., None]
        count = np.count_nonzero(support, axis=-1)[..., None]
        # Every supporting leg at its error limit (total = 0): share the load equally.
        equal = support / np.maximum(count, 1)
        share = np.divide(f_m, total, out=equal, where=total > 0)
        base = m.p_dz + np.asarray(d_move)[..., None]
        # eq6 = p_dz + d_move + K1z (share e_zsum - e_z)
        eq6 = share * np.asarray(e_zsum)[..., None]
        eq6 -= m.e_z
        eq6 *= p.K1z
        eq6 += base
        # eq7 = p_dz + d_move + K2z (0 - e_z) + K3z (p_ave_z - p_z)
        eq7 = np.subtract(0.0, m.e_z)
        eq7 *= p.K2z
        eq7 += base
        ave = p_ave_z - m.p_z
        ave *= p.K3z
        eq7 += ave
        return np.where(support, eq6, eq7)

    def x_command(self, m: Measurement, s_x: FloatArray, p_ave_x: FloatArray) -> FloatArray:
        """Eq. (8) for legs with s_x = 1 (limited to an error of r: ``x_limit``; its target
        ramped from the start to d: ``d_ramp``), eq. (9) for the others (a horizontal U's foot
        following the supporting legs' displacement: ``x_follow``)."""
        p = self.p
        d: FloatArray | float = self.body_distance_m
        ramp, x0 = p.d_ramp, m.p_x0
        if ramp > 0 and x0 is not None:
            frac = np.asarray(m.since_reset / ramp)[..., None]
            d = np.where(frac >= 1.0, d, x0 + (d - x0) * frac)
        if p.x_follow and x0 is not None:
            _, moved = self.group_average(m.p_x - x0, s_x)
            horizontal = np.abs(m.s_d[..., 0]) >= HORIZONTAL_U
            p_ave_x = np.where(horizontal, x0 + moved, p_ave_x)
        # eq8 = p_dx + K1x (d - p_x)
        eq8 = np.subtract(d, m.p_x)
        eq8 *= p.K1x
        eq8 += m.p_dx
        if p.x_limit:
            # |eq8 - p_x| <= max(r, |e_x|): the error grows no farther than r.
            bound = np.maximum(np.abs(m.e_x), p.r)
            eq8 = m.p_x + np.clip(eq8 - m.p_x, -bound, bound)
        # eq9 = p_dx + K2x (0 - e_x) + K3x (p_ave_x - p_x)
        eq9 = np.subtract(0.0, m.e_x)
        eq9 *= p.K2x
        eq9 += m.p_dx
        ave = p_ave_x - m.p_x
        ave *= p.K3x
        eq9 += ave
        return np.where(s_x > 0.0, eq8, eq9)

    def update(
        self, m: Measurement, d_move: FloatArray | float, z_ref: FloatArray | float
    ) -> Update:
        """IV-C steps 4–8 (one tick, or many: every array with the same leading dims)."""
        s_x, s_z = self.support_flags(m.s_d)
        e_zsum = self.load_sum(m.e_z, s_z)
        f_m = self.force_margin(s_z, m.e_x)
        p_ave, p_ave_x, p_ave_z = self.average_positions(m, s_x, s_z)
        return Update(
            p_dx=self.x_command(m, s_x, p_ave_x),
            p_dz=self.z_command(m, s_z, f_m, e_zsum, p_ave_z, d_move),
            s_x=s_x,
            s_z=s_z,
            f_m=f_m,
            e_zsum=e_zsum,
            p_ave=p_ave,
        )

    # ------------------------------------------------------ float transcription
    def _fallback_floats(self, s_x: list[float], s_dx: list[float]) -> None:
        """x_fallback of :meth:`support_flags` on floats, in place."""
        for legs in self._group_legs:
            if not any(map(s_x.__getitem__, legs)):
                scores = [s_dx[i] * self._sign_f[i] for i in legs]
                best = max(scores)
                for i, sc in zip(legs, scores, strict=True):
                    if sc >= best - X_FALLBACK_TIE:
                        s_x[i] = 1.0

    def _x_targets(
        self, p_x: list[float], support: Flat, s_x: list[float], ave_x: list[float]
    ) -> tuple[list[float], list[float]]:
        """Each leg's target x in eq. (8) (``d_ramp``) and in eq. (9) (``x_follow``), on floats,
        as :meth:`x_command`."""
        p, x0, groups = self.p, self._p_x0, self._leg_groups
        follow = [ave_x[g] for g in groups]
        if p.x_follow and x0:
            # Only eq. (9)'s legs (s_x = 0) use it, so the others need not be computed.
            sdx = support[0::2]
            legs = [i for i, sx in enumerate(s_x) if sx == 0.0 and abs(sdx[i]) >= HORIZONTAL_U]
            if legs:
                moved = self.group_means(list(map(operator.sub, p_x, x0)), s_x)
                for i in legs:
                    follow[i] = x0[i] + moved[groups[i]]
        d = self.body_distance_m
        frac = self._tick / p.d_ramp if p.d_ramp > 0 and x0 else 1.0
        aims = [a + (d - a) * frac for a in x0] if frac < 1.0 else [d] * len(groups)
        return aims, follow

    def fused_update(
        self, feet: Flat, support: Flat, e: Flat, p_d: Flat, d_move: float
    ) -> TickUpdate | None:
        """:meth:`update` (steps 4–8) on floats, the same operations in the same order.

        Used by :meth:`step` while no method of ``STEP_METHODS`` is overridden; numpy's
        per-call overhead would otherwise be most of the step. The tests hold it equal to
        :meth:`update` (values equal; numpy's SIMD max may differ only in the sign of a zero).
        """
        if not self._transcribed:
            return None
        p = self.p
        b2, b_span, r_sq = p.b2, p.b1 - p.b2, p.r * p.r
        k1z, k2z, k3z, k1x, k2x, k3x = p.K1z, p.K2z, p.K3z, p.K1x, p.K2x, p.K3x
        p_x, p_z = feet[0::3], feet[2::3]
        e_x, e_z = e[0::3], e[2::3]
        s_x: list[float] = []
        s_z: list[float] = []
        f_m: list[float] = []
        # Steps 4 (support_flags) and (5) (force_margin). f_x is never 0 (d > 0), so
        # sign(s_dx) == sign(f_x) is s_dx·sign(f_x) > 0. Inputs are finite (step checks), so
        # max/min need no NaN cases; the comparisons keep numpy's choice between ±0.
        for sdx, sdz, sf, ex in zip(support[0::2], support[1::2], self._sign_f, e_x, strict=True):
            s_x.append(1.0 if sdx * sf > 0.0 else 0.0)
            v = (sdz - b2) / b_span
            v = (1.0 if v > 1.0 else v) if v >= 0.0 else 0.0
            s_z.append(v)
            m = r_sq - ex * ex
            f_m.append(math.sqrt(m if m >= 0.0 else 0.0) * v)
        if p.x_fallback:
            self._fallback_floats(s_x, support[0::2])
        # Step 5 (load_sum).
        e_zsum = sum(e_z[1:], e_z[0])  # in leg order, as leg_sum
        # Step 7 (average_positions): each rung group's mean (group_means).
        ave_x = self.group_means(p_x, s_x)
        ave_z = self.group_means(p_z, s_z)
        groups = self._leg_groups
        aims, follow = self._x_targets(p_x, support, s_x, ave_x)
        # Eqs. (6)/(7) (z_command).
        total = sum([f for f, sz in zip(f_m, s_z, strict=True) if sz > 0.0])
        # Every supporting leg at its error limit (total = 0): equal shares, as z_command.
        equal = 1.0 / max(sum(sz > 0.0 for sz in s_z), 1) if total <= 0 else 0.0
        limit, r = p.x_limit, p.r
        p_dx: list[float] = []
        p_dz: list[float] = []
        for sx, sz, fm, ex, ez, px, pz, pdx, pdz, g, aim, fol in zip(
            s_x,
            s_z,
            f_m,
            e_x,
            e_z,
            p_x,
            p_z,
            p_d[0::3],
            p_d[2::3],
            groups,
            aims,
            follow,
            strict=True,
        ):
            base = pdz + d_move
            if sz > 0.0:
                share = fm / total if total > 0 else equal
                p_dz.append((share * e_zsum - ez) * k1z + base)
            else:
                p_dz.append(((0.0 - ez) * k2z + base) + (ave_z[g] - pz) * k3z)
            # Eqs. (8)/(9) (x_command).
            if sx > 0.0:
                new = (aim - px) * k1x + pdx
                if limit:  # as x_command: np.clip(new - px, -bound, bound) + px
                    ex_abs = -ex if ex < 0.0 else ex
                    bound = ex_abs if ex_abs > r else r
                    dev = new - px
                    dev = -bound if dev < -bound else (bound if dev > bound else dev)
                    new = px + dev
                p_dx.append(new)
            else:
                p_dx.append(((0.0 - ex) * k2x + pdx) + (fol - px) * k3x)
        return TickUpdate(
            p_dx=p_dx,
            p_dz=p_dz,
            s_x=s_x,
            s_z=s_z,
            f_m=f_m,
            e_zsum=e_zsum,
            p_ave=[ave_x[0], ave_z[0], ave_x[1], ave_z[1]],
        )
