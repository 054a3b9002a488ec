"""The ladder-climbing gait of paper III-B as a controller: phases 1-5, repeated.

:class:`ClimbGait` wraps a force-distribution controller (proposed, previous, or a user's
subclass) and offers the same Controller interface, so the loop, the recorder and replay drive
it unchanged. It starts hooked as before a lift (the posture of paper IV-D) with phase 5, then
repeats the cycle until ``rungs`` lifts are done. Per cycle, from the posture at the end of a
lift (the upper legs 5, 0, 1 on the rung at the body centre, the lower legs 2, 3, 4 one spacing
below):

1. ``hold``: every leg holds its command (the servos' compliance carries the robot); hooks
   that carry no load press onto their U's base, and those that meet no rung hook it again;
2. ``left``: legs 1 then 2 move to the next rungs (1 to the rung above, 2 to the rung at the
   body centre that 1 has just left); 3. ``mid``: legs 0 then 3; 4. ``right``: legs 5 then 4;
5. ``lift``: the wrapped controller runs (IV-C) and raises the body one rung spacing: still
   samples with d_move = 0, the lift at the paper's rate, settling samples.

The upper leg of each pair moves first: it vacates the place on the centre rung where its lower
partner hooks (their J1 share one y). One leg moves at a time, so five hold the ladder.

Each moving leg goes through the roles ``unload`` (its command follows its measured foot until
the position error E, the servo's load, falls below ``release_error``: released), ``unhook``
(out of the U along its supporting direction; a growing error means it is caught),
``swing`` (around the rungs, :mod:`asterisk_logs.gait.swing`), ``approach`` (towards the rung,
located from the other legs' measured feet, against the target's supporting direction; the
error along that direction rising by ``seat_error`` means the hook's base met the rung:
seated) and back to ``stance``. Seating and release come from the servo position errors, as the
paper uses the motors' compliance, never from simulator truth.

A leg that does not release, is caught, or finds no rung stops the gait (``stop_reason``): every
leg then holds, and the run ends with the fault named.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from asterisk_logs.backend import CONTROL_PERIOD_NS
from asterisk_logs.controllers.base import ControllerParams
from asterisk_logs.controllers.footspace import FootSpaceController
from asterisk_logs.controllers.previous import ThreeLegController
from asterisk_logs.controllers.state import ControllerState
from asterisk_logs.gait.params import (
    _APPROACH,
    _DONE,
    _HOLD,
    _LIFT,
    _RELIEF_GAIN,
    _STANCE,
    _SWING,
    _TRIM_STEP_M,
    _UNHOOK,
    _UNLOAD,
    LIFT_STEP_M,
    PAIRS,
    PHASES,
    PREVIOUS_SPEED_M_S,
    ROLES,
    GaitParams,
    lift_schedule,
)
from asterisk_logs.gait.transfer import LegTransfer
from asterisk_logs.gait.workspace import crossover_window
from asterisk_logs.geometry import N_LEGS, UPPER_LEGS
from asterisk_logs.kinematics import FloatArray, kinematics
from asterisk_logs.legmath import Flat

__all__ = ["PAIRS", "PHASES", "ROLES", "ClimbGait", "GaitParams"]


class ClimbGait(LegTransfer):
    """The climbing gait around a force-distribution controller (module docstring)."""

    params_type: ClassVar[type[GaitParams]] = GaitParams
    #: Names of the per-leg role codes in the state record.
    roles: ClassVar[tuple[str, ...]] = ROLES

    def __init__(self, inner: FootSpaceController, gait: GaitParams | None = None) -> None:
        self.inner = inner
        self.gait = gait or GaitParams()
        self.model = inner.model
        self.name = inner.name
        self._k = kinematics(self.model)
        self._tk = self._k.tick
        #: J1 holds its angle and every move is in the leg planes (the controller's j1_hold).
        self._planar = inner.holds_j1
        dt = CONTROL_PERIOD_NS * 1e-9
        self._swing_step = self.gait.swing_speed * dt
        self._approach_step = self.gait.approach_speed * dt
        step = LIFT_STEP_M
        if isinstance(inner, ThreeLegController):
            step = -PREVIOUS_SPEED_M_S * dt
        self.lift_schedule = lift_schedule(self.model.ladder.rung_spacing_m, step, self.gait)
        #: Heights [m] of the cycle's rung in the body frame the legs can work at in phases
        #: 1-4 (the workspace crossover, lowest and highest).
        self.hold_window_m = crossover_window(self.model, self.gait.min_clearance)
        self._upper = [leg in UPPER_LEGS for leg in range(N_LEGS)]
        self.events: list[str] = []
        self.stop_reason: str | None = None
        self._state: ControllerState | None = None
        self.reset_memory()

    # ------------------------------------------------------------ protocol
    @property
    def params(self) -> ControllerParams:
        """The wrapped controller's parameters (the gait's are :attr:`gait`)."""
        return self.inner.params

    @property
    def state(self) -> ControllerState:
        """The record of the last step, with the phase and the legs' roles."""
        if self._state is None:
            raise RuntimeError("no step has run yet: call step() first")
        return self._state

    @property
    def phase(self) -> int:
        """Index into :data:`PHASES` of the current phase."""
        return self._phase

    @property
    def rungs_climbed(self) -> int:
        """Body lifts completed."""
        return self._climbed

    def reset_memory(self) -> None:
        """Forget everything: the first lift (phase 5) comes first, no commands yet."""
        self._phase = _LIFT
        self._phase_tick = -1
        self._lift_tick = 0
        self._tick = 0
        self._climbed = 0
        self._p_d: Flat = []
        self._q_cmd: Flat = []
        self._role = [_STANCE] * N_LEGS
        self._rung = [0 if u else -1 for u in self._upper]  # relative to this cycle's top rung
        self._pair_at = 0
        self._seating: dict[int, list[float]] = {}
        self._reseat: list[int] = []
        self._slack = [0.0] * N_LEGS
        self._squeezers: set[int] = set()
        self._path: list[tuple[float, float]] = []
        self._sub_tick = 0
        self._quiet = 0
        self._approach_dir = (0.0, 0.0)
        self._baseline = 0.0
        self._baseline_across = 0.0
        self._trim = 0.0
        self._unhook_try = 0
        self._backing = False
        self._replan = False
        self._exit_base = (0.0, 0.0)
        self._s0 = 0.0
        self._press = 0
        self._press_across = 0.0
        self._press_s = 0.0
        self._rung_point = (0.0, 0.0)
        self._aim = (0.0, 0.0)
        self._s = 0.0
        self._tries = 0
        self._strikes = 0
        self._catch_side = 1.0
        self._catch_base = 0.0
        self._shift = 1.0
        self._retract = False
        self.stop_reason = None
        self.events = []

    def reset(self, q_measured: FloatArray) -> None:
        """Start from the measured posture, hooked as before a lift (paper-lift's start)."""
        self.reset_memory()
        q = np.asarray(q_measured, dtype=np.float64).ravel().tolist()
        self._q_cmd = list(q)
        self._p_d = self._tk.feet(q)

    def restore(self, state: ControllerState) -> None:
        """Forced replay of a gait is not defined: its memory is more than the logged record."""
        raise NotImplementedError(
            "the climbing gait cannot be restored from one logged record: replay climbs in "
            "free or resim mode"
        )

    def drain_events(self) -> list[str]:
        """Gait events since the last call (releases, seatings, faults), for ``/events``."""
        out, self.events = self.events, []
        return out

    # ------------------------------------------------------------ step
    def step(self, q_measured: FloatArray, d_move: float = 0.0) -> FloatArray:
        """One control period; ``d_move`` is ignored (the gait moves the body in phase 5)."""
        q = np.asarray(q_measured, dtype=np.float64)
        if q.shape != (N_LEGS, 3):
            raise ValueError(f"q_measured must have shape (6, 3), got {q.shape}")
        if not self._p_d:
            self.reset(q)
        q_flat = q.ravel().tolist()
        if self._phase == _LIFT:
            return self._lift_step(q)
        feet, support = self._tk.forward(q_flat)
        e = [a - b for a, b in zip(self._p_d, feet, strict=True)]
        if self._phase in (1, 2, 3) and self.stop_reason is None:
            self._transfer_tick(feet, support, e)
        elif self._phase == _HOLD:
            self._seat_tick(feet, support, e)
        self._regulate(feet, support, e)
        target = list(self._p_d)
        if self._planar:  # J1 held at its command (paper IV-A), the feet in those planes
            q_cmd, reachable = self._tk.inverse(target, self._q_cmd[0::3], True)
        else:
            q_cmd, reachable = self._tk.inverse(target, q_flat[0::3])
        self._q_cmd = q_cmd
        stance = [1.0 if r == _STANCE else 0.0 for r in self._role]
        e_mag = [math.sqrt(x * x + z * z) for x, z in zip(e[0::3], e[2::3], strict=True)]
        values = [
            *feet,
            *target,
            *e,
            *q_cmd,
            *support,
            *e_mag,
            *stance,
            *stance,
            *([0.0] * N_LEGS),
            *([0.0] * 4),
            *reachable,
        ]
        inner = self.inner
        self._record(np.array(values), inner.f_x1, inner.f_x2, 0.0, 0.0, 0.0)
        return self.state.q_cmd

    def _regulate(self, feet: Flat, support: Flat, e: Flat) -> None:
        """Hold the body where the gait needs it while legs come and go (phases 1-4).

        Height: the holding legs that can push up or down (their supporting direction within
        60 deg of vertical, towards the base of the U) move their feet so that the rung the
        cycle started on stays in :attr:`hold_window_m` in the body frame (ladder estimate):
        their compliance lets the body sag under the load a released leg gives up, and the
        upper legs leave that rung and the lower legs reach it only in a window a few mm high
        (III-C, Fig. 3; :func:`asterisk_logs.gait.workspace.crossover_window`).
        Distance: eq. (8), p_dx += K (d - p_x), on the holding legs that can push in x (their
        supporting direction within 60 deg of horizontal), only towards the base of the U (away
        from the base the hook would slide off its rung), and not beyond an x error of r.
        Paused while a hook leaves or meets its rung, so the rung keeps still for it.
        """
        if _UNHOOK in self._role or _APPROACH in self._role:
            return
        g = self.gait
        limit = g.free_travel
        ladder = self._ladder(feet, e, support, -1)
        sag = ladder.at(0, 0.0)[1] - self._hold_height()
        dz = -g.hold_gain_z * sag
        d = self.model.ladder.body_distance_m
        for leg in range(N_LEGS):
            if self._role[leg] != _STANCE or leg in self._seating:
                continue
            i = 3 * leg
            s_dx, s_dz = support[2 * leg], support[2 * leg + 1]
            loaded = math.hypot(e[i], e[i + 2]) > g.release_error
            if leg in self._squeezers:  # lets its load go, and holds
                if loaded:
                    self._p_d[i] -= _RELIEF_GAIN * e[i]
                    self._p_d[i + 2] -= _RELIEF_GAIN * e[i + 2]
                continue
            # A foot that carries no load moves nothing but its hook: it may take up the U's
            # play, then it stops (farther, it would drag its hook off the rung).
            if loaded:
                self._slack[leg] = 0.0
            free = limit <= 0 or self._slack[leg] < limit
            # A foot moved towards the base of its U presses the rung and moves the body; moved
            # the other way, or along the U, it would only slide its hook on the rung.
            if abs(s_dz) >= 0.5 and dz * s_dz < 0 and abs(e[i + 2]) < g.hold_error_limit and free:
                self._p_d[i + 2] += dz
                self._slack[leg] += abs(dz)
            push = g.hold_gain_x * (d - feet[i])
            if abs(s_dx) >= 0.5 and push * s_dx < 0 and abs(e[i]) < g.hold_error_limit and free:
                self._p_d[i] += push
                self._slack[leg] += abs(push)

    def _seat_tick(self, feet: Flat, support: Flat, e: Flat) -> None:
        """Phase 1: every hook that carries no load presses onto the base of its U.

        After a lift some hooks hang loose in their U's play (the previous method keeps legs 0,
        2, 4 from pressing, IV-E.1; the proposed method those it relieves). Each moves its foot
        against its supporting direction at the approach speed until the error against that
        direction rises by ``seat_error`` (the U's base met the rung) or it has moved
        ``seat_travel``. Pressed, the hook holds again and pins its rung along the U too (the
        ladder estimate of the next rungs). A hook that met nothing goes back onto its own rung
        (the moves of a transfer, to the same rung), one at a time. The phase lasts at least
        ``hold_ticks``, and until the presses and those moves are done.
        """
        g = self.gait
        if self._phase_tick == -1:  # the first sample of the phase
            self._slack = [0.0] * N_LEGS
            self._squeezers = self._find_squeezers(support, e)
        if self._phase_tick == -1 and g.seat_travel > 0:
            for leg in range(N_LEGS):
                i = 3 * leg
                if self._role[leg] == _STANCE and math.hypot(e[i], e[i + 2]) < g.release_error:
                    sx, sz = support[2 * leg], support[2 * leg + 1]
                    self._seating[leg] = [sx, sz, -(e[i] * sx + e[i + 2] * sz), 0.0]
        for leg, (sx, sz, base, moved) in list(self._seating.items()):
            i = 3 * leg
            against = -(e[i] * sx + e[i + 2] * sz)
            if against - base > g.seat_error:
                self.events.append(f"gait: leg {leg} pressed onto its rung ({moved * 1e3:.1f} mm)")
                del self._seating[leg]
            elif moved >= g.seat_travel:  # (the step that passes it included)
                self.events.append(
                    f"gait: leg {leg} met no rung within {moved * 1e3:.0f} mm: hooks it again"
                )
                del self._seating[leg]
                self._reseat.append(leg)
            else:
                step = self._approach_step
                self._p_d[i] -= step * sx
                self._p_d[i + 2] -= step * sz
                self._seating[leg][3] = moved + step
        if self._seating:
            return
        if self.stop_reason is not None:
            return
        if self._reseat:
            self._move_leg(self._reseat[0], feet, support, e)
        elif self._phase_tick + 1 >= g.hold_ticks:
            self._enter(1)

    def _find_squeezers(self, support: Flat, e: Flat) -> set[int]:
        """Holding legs that pull their rung against the leg that carries it (phase 1 start).

        A leg whose supporting direction points within 60 deg of downwards cannot carry the
        robot's weight (paper IV-B: s_z = 0), so a load above ``squeeze_error`` on it is
        internal force: after the proposed lift at 340 mm legs 2 and 4 pull (+14, -11) N
        against leg 3's (-34, +36) N (simulator truth), and leg 3's J3 stalls. Such a leg lets
        its load go (the command follows its foot) and the hold law leaves it alone until it
        moves; ``squeeze_error`` 0: never.
        """
        g = self.gait
        if g.squeeze_error <= 0:
            return set()
        found = {
            leg
            for leg in range(N_LEGS)
            if self._role[leg] == _STANCE
            and support[2 * leg + 1] <= -0.5
            and math.hypot(e[3 * leg], e[3 * leg + 2]) > g.squeeze_error
        }
        if found:
            legs = ", ".join(str(leg) for leg in sorted(found))
            who = f"legs {legs} pull their" if len(found) > 1 else f"leg {legs} pulls its"
            self.events.append(f"gait: {who} rung against its carrier: let go")
        return found

    def _hold_height(self) -> float:
        """Height of the cycle's rung to hold: the middle of the window, or, while an upper leg
        gets ready to leave that rung (it reaches down to it), 1 mm from the window's top, and
        while a lower leg goes to it (it reaches up), 1 mm from the bottom."""
        lo, hi = self.hold_window_m
        for leg, role in enumerate(self._role):
            if role in (_UNLOAD, _UNHOOK) and self._upper[leg]:
                return hi - 0.001
            if role in (_SWING, _APPROACH) and not self._upper[leg]:
                return lo + 0.001
        return 0.5 * (lo + hi)

    def _record(  # noqa: PLR0917 (one record)
        self, values: FloatArray, f_x1: float, f_x2: float, e_zsum: float, d: float, z: float
    ) -> None:
        self._state = ControllerState(
            self._tick, values, f_x1, f_x2, e_zsum, d, z, self._phase, tuple(self._role)
        )
        self._tick += 1
        self._phase_tick += 1

    def _enter(self, phase: int) -> None:
        self._phase = phase
        self._lift_tick = 0
        self._phase_tick = -1  # _record counts the entering tick as 0
        self._pair_at = 0
        self.events.append(f"gait: phase {PHASES[phase]} (cycle {self._climbed + 1})")

    # ------------------------------------------------------------ phase 5
    def _lift_step(self, q: FloatArray) -> FloatArray:
        k = self._lift_tick  # samples of the wrapped controller in this lift
        if k == 0:  # it takes over from servos holding the gait's last goals
            self.inner.reset(q, np.array(self._q_cmd).reshape(N_LEGS, 3))
        self._lift_tick += 1
        sched = self.lift_schedule
        d_move = sched[k] if k < len(sched) else 0.0
        settling = k >= len(sched) - int(self.gait.settle_ticks)
        if settling and self._state is not None:
            # Finish at the height the next transfers work at: the rung the upper legs now
            # hold at the middle of the crossover window, as the hooks locate it.
            st0 = self._state
            ladder = self._ladder(
                st0.p.ravel().tolist(), st0.e.ravel().tolist(), st0.s_d.ravel().tolist(), -1
            )
            lo, hi = self.hold_window_m
            top = max(self._rung[leg] for leg in range(N_LEGS) if self._upper[leg])
            off = ladder.at(top, 0.0)[1] - 0.5 * (lo + hi)
            d_move = -max(-_TRIM_STEP_M, min(_TRIM_STEP_M, 0.1 * off))
        q_cmd = self.inner.step(q, d_move)
        st = self.inner.state
        self._q_cmd = q_cmd.ravel().tolist()
        self._p_d = st.p_d.ravel().tolist()
        self._record(np.array(st.values), st.f_x1, st.f_x2, st.e_zsum, st.d_move, st.z_ref)
        if k + 1 >= len(sched):
            self._climbed += 1
            self._rung = [0 if u else -1 for u in self._upper]
            self.events.append(f"gait: body lifted, {self._climbed} rung(s) climbed")
            if self._climbed >= self.gait.rungs:
                self._enter(_DONE)
                self.stop_reason = "done"
            else:
                self._enter(_HOLD)
        return self.state.q_cmd

    # ------------------------------------------------------------ phases 2-4
