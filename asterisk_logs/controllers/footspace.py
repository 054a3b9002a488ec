"""Shared machinery of the foot-position controllers: measure, update commands, solve IK, record.

Subclasses implement :meth:`FootSpaceController.update`, which turns one tick's measurement into
new commanded foot positions; this class does the kinematics around it (paper IV-C steps 2, 3, 5
and 9) and keeps the only memory a controller has: the commanded foot positions p_d, the
reference height z_ref, and since its reset the feet's x then and the samples counted.
"""

from __future__ import annotations

import math
import operator
from typing import ClassVar

import numpy as np

from asterisk_logs.analysis.forces import horizontal_forces
from asterisk_logs.controllers.base import ControllerParams, ControllerState
from asterisk_logs.controllers.measurement import (
    Measurement,
    TickUpdate,
    Update,
    force_margin_eq5,
    leg_sum,
    tick_measurement,
    tick_update,
)
from asterisk_logs.controllers.state import STATE_SIZE, fill_states, state_values
from asterisk_logs.errors import MeasurementError
from asterisk_logs.geometry import N_JOINTS, N_LEGS, UPPER_LEGS, RobotModel
from asterisk_logs.kinematics import FloatArray, kinematics
from asterisk_logs.legmath import Flat, all_finite, error_magnitudes

__all__ = [
    "FootSpaceController",
    "Measurement",
    "TickUpdate",
    "Update",
    "force_margin_eq5",
    "leg_sum",
]


def _first_bad(values: Flat) -> str:
    """Name the first non-finite value of a flat (6 x 3) tick: 'leg 2 [1] = nan'."""
    for i, v in enumerate(values):
        if not math.isfinite(v):
            return f"leg {i // 3} [{i % 3}] = {v}"
    return "values so large that their sum overflows"


class FootSpaceController:
    """Base of the paper's controllers; see the module docstring."""

    name: ClassVar[str] = "footspace"
    #: Speed of the body reference in a lift [m/s] (:mod:`asterisk_logs.lift`); None: the
    #: paper's d_move of -1 mm per sample.
    lift_speed_m_s: ClassVar[float | None] = None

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
        #: Commanded foot positions (18 floats, leg-major); empty until reset.
        self._p_d_flat: Flat = []
        #: Each leg's J1 angle since the reset [rad] (:attr:`holds_j1`).
        self._plane: Flat = []
        #: Each foot's measured x at the first step after the last reset [m].
        self._p_x0: Flat = []
        self._z_ref = 0.0
        #: Use :meth:`fused_update` (floats) when the class offers one; False forces the
        #: overridable numpy methods (the tests compare the two).
        self.fused = True
        self._tick = 0
        #: Whether the last reset stepped the servos' goals (to the measured feet), so that
        #: ``start_ramp`` ramps the corrections in; a reset onto held goals has no step.
        self._stepped = True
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
    def reset(self, q_measured: FloatArray, q_commanded: FloatArray | None = None) -> None:
        """Start from the measured posture: commanded foot positions := measured ones.

        ``q_commanded``: take over from servos already holding these goals (a gait switching
        the controller on mid-run): p_d := their foot positions, so the legs keep their load;
        the goals do not step, so ``start_ramp`` does not apply.
        """
        q = np.asarray(q_measured, dtype=np.float64)
        p = self._k.forward(q)
        held = p if q_commanded is None else self._k.forward(np.asarray(q_commanded, np.float64))
        self._p_d_flat = held.ravel().tolist()
        q_held = q if q_commanded is None else np.asarray(q_commanded, np.float64)
        self._plane = q_held[:, 0].tolist()
        self._p_x0 = []  # the first step's measured feet
        self._z_ref = self.initial_reference(p)
        self._tick = 0
        self._stepped = q_commanded is None
        self._state = None

    def initial_reference(self, p: FloatArray) -> float:
        """Reference height z_ref at reset [m] (the previous method overrides it)."""
        return 0.0

    @property
    def holds_j1(self) -> bool:
        """Whether J1 holds its angle of the reset (parameter ``j1_hold``; paper IV-A: the
        body moves by J2 and J3) instead of following the feet's y."""
        return bool(getattr(self.params, "j1_hold", False))

    @property
    def needs_start(self) -> bool:
        """Whether :meth:`update` uses the feet's x at the start (``Measurement.p_x0``)."""
        return False

    @property
    def start_ramp(self) -> float:
        """Samples over which the commands' corrections ramp in after a reset that stepped the
        servos' goals to the measured feet (parameter ``start_ramp``; 0: the full correction
        from the first sample). A reset onto held goals (``q_commanded``) does not ramp."""
        return float(getattr(self.params, "start_ramp", 0.0)) if self._stepped else 0.0

    def restore(self, state: ControllerState, start: ControllerState | None = None) -> None:
        """Continue as if ``state`` had been the last step (forced replay).

        ``start``: the record of the first step after the reset (tick 0), whose measured feet
        the controller keeps; required after tick 0 by a controller that uses them
        (:attr:`needs_start`), never taken from an earlier run.
        """
        if start is None and state.tick == 0:
            start = state
        if start is not None:
            if start.tick != 0:
                raise ValueError(f"start is the record of tick {start.tick}: pass that of tick 0")
            self._p_x0 = np.asarray(start.p, dtype=np.float64)[:, 0].tolist()
        elif self.needs_start:
            raise ValueError(
                f"{self.name} restored at tick {state.tick} without its start: pass "
                "start=the record of tick 0 (eqs. (8)/(9) use the feet's x then)"
            )
        else:
            self._p_x0 = []
        self._p_d_flat = np.asarray(state.p_d, dtype=np.float64).ravel().tolist()
        # The held J1 angles are the commanded ones (a reset takes them inside J1's range).
        self._plane = np.asarray(state.q_cmd, dtype=np.float64)[:, 0].tolist()
        self._z_ref = float(state.z_ref)
        self._tick = int(state.tick) + 1
        self._stepped = True  # a log's ticks count from a reset from the measured posture
        self._state = state

    # --------------------------------------------------------------- step
    def update(
        self, m: Measurement, d_move: FloatArray | float, z_ref: FloatArray | float
    ) -> Update:
        """New commanded foot positions from one tick's measurement (subclasses).

        Written with elementwise numpy, it also serves forced replay on many ticks at once
        (:meth:`forced`): every array then has leading dimensions (T, ...).
        """
        raise NotImplementedError

    def fused_update(
        self, feet: Flat, support: Flat, e: Flat, p_d: Flat, d_move: float
    ) -> TickUpdate | None:
        """The same as :meth:`update` on flat float lists, or None to use :meth:`update`.

        ``feet``, ``e``, ``p_d``: 18 values (x y z per leg); ``support``: 12 (s_dx s_dz per leg)
        (:mod:`asterisk_logs.legmath`). A built-in controller returns its float transcription of
        :meth:`update` here while no step method is overridden; the tests hold the two equal.
        """
        return None

    def step(self, q_measured: FloatArray, d_move: float) -> FloatArray:
        """One control period: measured angles (6, 3) [rad], body motion [m] -> commands (6, 3)."""
        q = np.asarray(q_measured, dtype=np.float64)
        if q.shape != (N_LEGS, N_JOINTS):
            raise ValueError(f"q_measured must have shape (6, 3), got {q.shape}")
        if not self._p_d_flat:
            self.reset(q)
        values, e_zsum, z_ref = self.advance(q.ravel().tolist(), d_move)
        self._state = ControllerState(
            tick=self._tick - 1,
            values=np.array(values),
            f_x1=self.f_x1,
            f_x2=self.f_x2,
            e_zsum=e_zsum,
            d_move=float(d_move),
            z_ref=z_ref,
        )
        return self._state.q_cmd

    def advance(
        self, q_flat: Flat, d_move: float, checked: bool = False
    ) -> tuple[Flat, float, float]:
        """:meth:`step` on a flat list of the 18 angles, returning the state as floats.

        Returns (the tick's STATE_LAYOUT buffer as a list, e_zsum, z_ref); :attr:`state` is not
        updated. The controller must have been reset. Free replay calls this directly, with
        ``checked=True`` once it has checked the whole log's inputs are finite.
        """
        if not checked and not (all_finite(q_flat) and math.isfinite(d_move)):
            raise MeasurementError(
                f"tick {self._tick}: non-finite input ({_first_bad(q_flat)}, d_move = {d_move})",
                "pass only fresh, valid readings to step(); hold the last command otherwise",
            )
        tk = self._k.tick
        # IV-C steps 2, 3, 5: foot positions, errors and supporting directions from the angles.
        feet, support = tk.forward(q_flat)
        if self._tick == 0:
            self._p_x0 = feet[0::3]
        p_d = self._p_d_flat
        # The paper's error: commanded minus measured (eq. (11) writes it p_d - p).
        e = list(map(operator.sub, p_d, feet))
        z_ref = self._z_ref + d_move
        # A fused (float) update of finite inputs is finite; an overridden one is checked.
        u = self.fused_update(feet, support, e, p_d, d_move) if self.fused else None
        overridden = u is None
        if u is None:
            u = self._numpy_update(feet, support, e, p_d, d_move, z_ref)
        ramp = self.start_ramp
        if ramp > 0 and self._tick + 1 < ramp:  # start_ramp: a fraction of the correction
            w = (self._tick + 1) / ramp
            p_dx = [a + (b - a) * w for a, b in zip(p_d[0::3], u.p_dx, strict=True)]
            p_dz = [a + (b - a) * w for a, b in zip(p_d[2::3], u.p_dz, strict=True)]
            u = u._replace(p_dx=p_dx, p_dz=p_dz)
        # Step 9: joint commands by inverse kinematics: J1 held (j1_hold), or its branch
        # following the measured q1.
        target = p_d.copy()
        target[0::3] = u.p_dx
        target[2::3] = u.p_dz
        if overridden and not all_finite(target):
            raise MeasurementError(
                f"tick {self._tick}: {self.name} computed non-finite foot targets "
                f"({_first_bad(target)})",
                "check the overridden step methods of the controller for division by zero",
            )
        hold = self.holds_j1
        q_cmd, reachable = tk.inverse(target, self._plane if hold else q_flat[0::3], hold)
        if not all(reachable):
            # Anti-windup: command what the leg can reach, not a target that runs away.
            for leg, ok in enumerate(reachable):
                if not ok:
                    target[3 * leg : 3 * leg + 3] = tk.foot(leg, q_cmd)
        e_mag = error_magnitudes(e)
        values = state_values(
            p=feet,
            p_d=target,
            e=e,
            q_cmd=q_cmd,
            s_d=support,
            E=e_mag,
            s_x=u.s_x,
            s_z=u.s_z,
            f_m=u.f_m,
            p_ave=u.p_ave,
            reachable=reachable,
        )
        self._p_d_flat = target
        self._z_ref = z_ref
        self._tick += 1
        return values, float(u.e_zsum), z_ref

    def forced(  # noqa: PLR0917 (arrays of one situation each)
        self,
        q: FloatArray,
        p_d_prev: FloatArray,
        z_ref_prev: FloatArray,
        d_move: FloatArray,
        p: FloatArray | None = None,
        s_d: FloatArray | None = None,
        out: FloatArray | None = None,
        since_reset: FloatArray | None = None,
    ) -> FloatArray:
        """Forced replay, vectorised: the one-step response to many logged situations at once.

        For each tick t: the controller as it was after tick t-1 (commanded feet ``p_d_prev``
        (T, 6, 3), reference ``z_ref_prev`` (T,)) is given the measured angles ``q`` (T, 6, 3) and
        ``d_move`` (T,). ``p`` (T, 6, 3) and ``s_d`` (T, 6, 2), the measured feet and supporting
        directions, are computed from ``q`` unless given (replay passes the logged ones: the same
        model and angles). ``since_reset`` (T,): each tick's samples since the controller's
        last :meth:`reset` (its logged tick; None: long after it), whose feet's x it keeps.
        Returns (T, STATE_SIZE + 2): the state buffers in STATE_LAYOUT order,
        then e_zsum and z_ref (written into ``out`` if given). The same step methods as
        :meth:`step`, on arrays; the IK is numpy's (last-bit differences from the float path).
        """
        if self.needs_start and (since_reset is None or not self._p_x0):
            raise ValueError(
                f"{self.name}: forced() needs the start: step tick 0 after reset() first, and "
                "pass since_reset (each row's logged tick)"
            )
        k = self._k
        q = np.asarray(q, dtype=np.float64)
        if p is None or s_d is None:
            p, s_d = k.feet_and_supporting(q)
        e = p_d_prev - p
        # Contiguous components: the step methods' elementwise numpy runs on them several times.
        c = np.ascontiguousarray
        m = Measurement(
            p_x=c(p[..., 0]),
            p_y=c(p[..., 1]),
            p_z=c(p[..., 2]),
            e_x=c(e[..., 0]),
            e_z=c(e[..., 2]),
            s_d=s_d,
            p_dx=c(p_d_prev[..., 0]),
            p_dz=c(p_d_prev[..., 2]),
            p_x0=np.array(self._p_x0) if self._p_x0 else None,
            since_reset=math.inf if since_reset is None else np.asarray(since_reset, np.float64),
        )
        z_ref = z_ref_prev + d_move
        u = self.update(m, d_move, z_ref)
        target = np.array(p_d_prev)
        target[..., 0] = u.p_dx
        target[..., 2] = u.p_dz
        ramp = self.start_ramp
        if ramp > 0 and since_reset is not None:  # start_ramp, as in advance()
            w = np.asarray(since_reset, np.float64)[..., None] + 1.0
            w /= ramp
            early = w < 1.0
            for axis in (0, 2):
                prev = p_d_prev[..., axis]
                ramped = prev + (target[..., axis] - prev) * w
                target[..., axis] = np.where(early, ramped, target[..., axis])
        hold = self.holds_j1
        if hold and not self._plane:
            raise ValueError(f"{self.name}: forced() holds J1: reset() or restore() it first")
        ref = np.broadcast_to(np.array(self._plane), q.shape[:-1]) if hold else q[..., 0]
        sol = k.inverse(target, ref, with_excess=False, planar=hold)
        reachable = sol.reachable
        ticks, legs = np.nonzero(~reachable)
        if len(ticks):  # anti-windup: the reached foot, for the clamped legs only
            target[ticks, legs] = k.forward_legs(sol.q[ticks, legs], legs)
        n = q.shape[0]
        if out is None:
            out = np.empty((n, STATE_SIZE + 2))
        e_norm = np.sqrt(m.e_x * m.e_x + m.e_z * m.e_z)
        fill_states(
            out[:, :STATE_SIZE],
            p=p,
            p_d=target,
            e=e,
            q_cmd=sol.q,
            s_d=s_d,
            E=e_norm,
            s_x=u.s_x,
            s_z=u.s_z,
            f_m=u.f_m,
            p_ave=u.p_ave,
            reachable=reachable,
        )
        out[:, STATE_SIZE] = u.e_zsum
        out[:, STATE_SIZE + 1] = z_ref
        return out

    def _numpy_update(  # noqa: PLR0917 (internal)
        self, feet: Flat, support: Flat, e: Flat, p_d: Flat, d_move: float, z_ref: float
    ) -> TickUpdate:
        """Run the overridable :meth:`update` on (6,) arrays and return its result as lists."""
        m = tick_measurement(feet, support, e, p_d, self._p_x0, float(self._tick))
        return tick_update(self.update(m, d_move, z_ref))

    # ------------------------------------------------------ shared pieces
    def group_average(
        self, values: FloatArray, weights: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Mean of ``values`` over the legs with weight > 0, per rung group (any leading dims).

        Returns ((..., 2) upper/lower means, (..., 6) each leg's group mean). A group with no such
        leg falls back to the mean over all its legs (they hold the same rung). Sums run in leg
        order (:func:`leg_sum`), as in :meth:`group_means`.
        """
        if values.ndim == 1:  # one tick: the float loop costs less than a dozen numpy calls
            one = np.array(self.group_means(values.tolist(), weights.tolist()))
            return one, one[self._leg_group]
        means = []
        for legs in self._group_legs:
            idx = list(legs)
            v = values[..., idx]
            chosen = weights[..., idx] > 0
            n = np.count_nonzero(chosen, axis=-1)
            some = leg_sum(v, chosen) / np.maximum(n, 1)
            means.append(np.where(n > 0, some, leg_sum(v) / len(idx)))
        out = np.stack(means, axis=-1)
        return out, out[..., self._leg_group]

    def group_means(self, values: list[float], weights: list[float]) -> list[float]:
        """:meth:`group_average` of one tick on floats: [upper mean, lower mean]."""
        means = []
        for legs in self._group_legs:
            chosen = [values[i] for i in legs if weights[i] > 0] or [values[i] for i in legs]
            means.append(sum(chosen) / len(chosen))
        return means
