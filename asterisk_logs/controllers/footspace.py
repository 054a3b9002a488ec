"""Shared machinery of the foot-position controllers: measure, update commands, solve IK, record.

Subclasses implement :meth:`FootSpaceController.update`, which turns one tick's measurement into
new commanded foot positions; this class does the kinematics around it (paper IV-C steps 2, 3, 5
and 9) and keeps the only memory a controller has: the commanded foot positions p_d and the
reference height z_ref.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from asterisk_logs.analysis.forces import horizontal_forces
from asterisk_logs.controllers.base import ControllerParams, ControllerState
from asterisk_logs.geometry import N_LEGS, UPPER_LEGS, RobotModel
from asterisk_logs.kinematics import SCALAR_MATH_ERRORS, BoolArray, FloatArray, kinematics

__all__ = ["FootSpaceController", "Measurement", "Update", "force_margin_eq5"]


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
    """One tick's measured quantities (body frame, per leg (6,) component arrays) [m]."""

    p_x: FloatArray
    p_y: FloatArray
    p_z: FloatArray
    e_x: FloatArray
    e_z: FloatArray
    s_d: FloatArray
    p_dx: FloatArray
    p_dz: FloatArray


@dataclass(frozen=True, eq=False, slots=True)
class Update:
    """New commanded foot positions and the internals that produced them."""

    p_dx: FloatArray
    p_dz: FloatArray
    s_x: FloatArray
    s_z: FloatArray
    f_m: FloatArray
    e_zsum: float
    p_ave: FloatArray


class FootSpaceController:
    """Base of the paper's controllers; see the module docstring."""

    name: ClassVar[str] = "footspace"

    def __init__(self, model: RobotModel, params: ControllerParams) -> None:
        self.model = model
        self._params = params
        self._k = kinematics(model)
        self.upper = np.array([leg in UPPER_LEGS for leg in range(N_LEGS)])
        # Rung groups for group_average: the legs of each (upper, lower) and each leg's group.
        self._group_legs = (
            tuple(int(i) for i in np.flatnonzero(self.upper)),
            tuple(int(i) for i in np.flatnonzero(~self.upper)),
        )
        self._leg_group = np.where(self.upper, 0, 1)
        self.f_x1, self.f_x2 = horizontal_forces(
            model.weight_n, model.ladder.rung_spacing_m, model.ladder.body_distance_m
        )
        #: Signed horizontal rung force of each leg's rung (paper IV-C step 1) [N].
        self.f_x_leg = np.where(self.upper, self.f_x1, self.f_x2)
        self.body_distance_m = model.ladder.body_distance_m
        self._p_d: FloatArray | None = None
        self._z_ref = 0.0
        self._tick = 0
        self._state: ControllerState | None = None

    @property
    def params(self) -> ControllerParams:
        """The controller's frozen parameters."""
        return self._params

    @property
    def state(self) -> ControllerState:
        """The record of the last step."""
        if self._state is None:
            raise RuntimeError("no step has run yet: call step() first")
        return self._state

    # ------------------------------------------------------------- memory
    def reset(self, q_measured: FloatArray) -> None:
        """Start from the measured posture: commanded foot positions := measured ones."""
        q = np.asarray(q_measured, dtype=np.float64)
        self._p_d = self._k.forward(q)
        self._z_ref = self.initial_reference(self._p_d)
        self._tick = 0
        self._state = None

    def initial_reference(self, p: FloatArray) -> float:
        """Reference height z_ref at reset [m] (the previous method overrides it)."""
        return 0.0

    def restore(self, state: ControllerState) -> None:
        """Continue as if ``state`` had been the last step (forced replay)."""
        self._p_d = np.array(state.p_d, dtype=np.float64)
        self._z_ref = float(state.z_ref)
        self._tick = int(state.tick) + 1
        self._state = state

    # --------------------------------------------------------------- step
    def update(self, m: Measurement, d_move: float, z_ref: float) -> Update:
        """New commanded foot positions from one tick's measurement (subclasses)."""
        raise NotImplementedError

    def step(self, q_measured: FloatArray, d_move: float) -> FloatArray:
        """One control period: measured angles (6, 3) [rad], body motion [m] -> commands (6, 3)."""
        q = np.asarray(q_measured, dtype=np.float64)
        if self._p_d is None:
            self.reset(q)
        assert self._p_d is not None
        k = self._k
        # IV-C steps 2, 3, 5: foot positions, errors and supporting directions from the angles.
        # The leg formulas run on Python floats for one tick (kinematics._ScalarOps); numpy
        # evaluates the same formulas if the floats fail (inf input).
        q_rows = q.tolist()
        try:
            feet, support = k._forward_legs(q_rows)
            p = np.array(feet)
            s_d = np.array(support)
        except SCALAR_MATH_ERRORS:
            sp, cp, _, _, s23, c23, a, b = k._planar(q)
            p = k._foot(sp, cp, a, b)
            s_d = k._supporting(cp, s23, c23)
        p_d = self._p_d
        e = p - p_d
        e_x = e[:, 0]
        e_z = e[:, 2]
        m = Measurement(
            p_x=p[:, 0],
            p_y=p[:, 1],
            p_z=p[:, 2],
            e_x=e_x,
            e_z=e_z,
            s_d=s_d,
            p_dx=p_d[:, 0],
            p_dz=p_d[:, 2],
        )
        z_ref = self._z_ref + d_move
        u = self.update(m, d_move, z_ref)
        # Step 9: joint commands by inverse kinematics; the J1 branch follows the measured q1.
        target = np.empty((N_LEGS, 3))
        target[:, 0] = u.p_dx
        target[:, 1] = p_d[:, 1]
        target[:, 2] = u.p_dz
        q_cmd, reachable, cmd_rows = self._solve(target, q, q_rows)
        if not reachable.all():
            # Anti-windup: command what the leg can reach, not a target that runs away.
            try:
                reached = np.array(k._feet_legs(cmd_rows)) if cmd_rows else k.forward(q_cmd)
            except SCALAR_MATH_ERRORS:
                reached = k.forward(q_cmd)
            target = np.where(reachable[:, None], target, reached)
        self._state = ControllerState(
            tick=self._tick,
            p=p,
            p_d=target,
            e=e,
            E=np.hypot(e_x, e_z),
            s_d=s_d,
            s_x=u.s_x,
            s_z=u.s_z,
            f_m=u.f_m,
            q_cmd=q_cmd,
            reachable=reachable,
            f_x1=self.f_x1,
            f_x2=self.f_x2,
            e_zsum=u.e_zsum,
            p_ave=u.p_ave,
            d_move=float(d_move),
            z_ref=z_ref,
        )
        self._p_d = target
        self._z_ref = z_ref
        self._tick += 1
        return q_cmd

    def _solve(
        self, target: FloatArray, q: FloatArray, q_rows: list[list[float]]
    ) -> tuple[FloatArray, BoolArray, list[list[float]]]:
        """IK of the targets (6, 3), J1 branch from the measured q1.

        Returns (q_cmd, reachable, q_cmd as rows of floats, empty if numpy had to solve).
        """
        k = self._k
        try:
            x, y, z = target.T.tolist()
            rows, ok = k._inverse_legs(x, y, z, [row[0] for row in q_rows])
            return np.array(rows), np.array(ok), rows
        except SCALAR_MATH_ERRORS:
            sol = k._inverse(target[:, 0], target[:, 1], target[:, 2], q[:, 0])
            return sol.q, sol.in_reach & sol.in_range, []

    # ------------------------------------------------------ shared pieces
    def group_average(
        self, values: FloatArray, weights: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Mean of ``values`` over the legs with weight > 0, per rung group.

        Returns ((2,) upper/lower means, (6,) each leg's group mean). A group with no such leg
        falls back to the mean over all its legs (they hold the same rung).
        """
        v = values.tolist()
        w = weights.tolist()
        means = []
        for legs in self._group_legs:
            chosen = [v[i] for i in legs if w[i] > 0] or [v[i] for i in legs]
            means.append(sum(chosen) / len(chosen))  # = np.mean for up to 3 legs, bit for bit
        out = np.array(means)
        return out, out[self._leg_group]
