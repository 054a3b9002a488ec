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

from asterisk_logs.controllers.base import ControllerParams
from asterisk_logs.controllers.footspace import FootSpaceController
from asterisk_logs.controllers.state import ControllerState, state_values
from asterisk_logs.gait.holding import HoldLaw
from asterisk_logs.gait.margin import spare_servos
from asterisk_logs.gait.params import (
    ALIGN_STEP_RAD,
    PAIRS,
    PHASES,
    ROLES,
    TRIM_STEP_M,
    GaitParams,
    lift_schedule,
)
from asterisk_logs.gait.planning import Planner
from asterisk_logs.gait.state import Cycle, Move
from asterisk_logs.gait.transfer import LegTransfer
from asterisk_logs.gait.workspace import crossover_window
from asterisk_logs.geometry import N_LEGS
from asterisk_logs.kinematics import FloatArray, kinematics
from asterisk_logs.legmath import Flat, error_magnitudes
from asterisk_logs.lift import lift_step_m
from asterisk_logs.phases import GaitPhase, LegRole

__all__ = ["PAIRS", "PHASES", "ROLES", "ClimbGait", "GaitParams"]


class ClimbGait:
    """The climbing gait around a force-distribution controller (module docstring).

    Its memory is :attr:`cycle` (phase, roles, rungs, commands) and :attr:`move` (the moving
    leg's); :attr:`plan` plans where a leg goes, :attr:`mover` moves it and :attr:`hold` keeps
    the body where the gait needs it meanwhile (:mod:`asterisk_logs.gait.holding`).
    """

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
        step = lift_step_m(inner)
        self.lift_schedule = lift_schedule(self.model.ladder.rung_spacing_m, step, self.gait)
        #: Heights [m] of the cycle's rung in the body frame the legs can work at in phases
        #: 1-4 (the workspace crossover, lowest and highest).
        self.hold_window_m = crossover_window(self.model, self.gait.min_clearance)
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
    def phase(self) -> GaitPhase:
        """The current phase."""
        return self.cycle.phase

    @property
    def rungs_climbed(self) -> int:
        """Body lifts completed."""
        return self.cycle.climbed

    @property
    def stop_reason(self) -> str | None:
        """Why the gait ended ("done", "gait fault: ..."), or None while it runs."""
        return self.cycle.stop_reason

    @stop_reason.setter
    def stop_reason(self, value: str | None) -> None:
        self.cycle.stop_reason = value

    @property
    def events(self) -> list[str]:
        """Gait events not yet drained."""
        return self.cycle.events

    def reset_memory(self) -> None:
        """Forget everything: the first lift (phase 5) comes first, no commands yet."""
        self.cycle = Cycle()
        self.move = Move()
        self.plan = Planner(
            self.gait,
            model=self.model,
            tk=self._tk,
            planar=self._planar,
            cycle=self.cycle,
            move=self.move,
        )
        self.mover = LegTransfer(self.plan)
        self.hold = HoldLaw(self.plan, self.hold_window_m)

    def reset(self, q_measured: FloatArray) -> None:
        """Start from the measured posture, hooked as before a lift (paper-lift's start)."""
        self.reset_memory()
        q = np.asarray(q_measured, dtype=np.float64).ravel().tolist()
        self.cycle.q_cmd = list(q)
        self.cycle.p_d = self._tk.feet(q)

    def drain_events(self) -> list[str]:
        """Gait events since the last call (releases, seatings, faults), for ``/events``."""
        out, self.cycle.events = self.cycle.events, []
        return out

    # ------------------------------------------------------------ step
    def step(self, q_measured: FloatArray, d_move: float = 0.0) -> FloatArray:
        """One control period; ``d_move`` is ignored (the gait moves the body in phase 5)."""
        q = np.asarray(q_measured, dtype=np.float64)
        if q.shape != (N_LEGS, 3):
            raise ValueError(f"q_measured must have shape (6, 3), got {q.shape}")
        if not self.cycle.p_d:
            self.reset(q)
        q_flat = q.ravel().tolist()
        if self.cycle.phase == GaitPhase.LIFT:
            return self._lift_step(q)
        feet, support = self._tk.forward(q_flat)
        holding = [r == LegRole.STANCE for r in self.cycle.role]
        p_d, q_cmd = self.cycle.p_d, self.cycle.q_cmd
        spared = spare_servos(p_d, feet, q_flat, q_cmd, holding, spare=self.gait.servo_spare)
        self.cycle.note_spared(spared)
        e = [a - b for a, b in zip(self.cycle.p_d, feet, strict=True)]
        if all(holding):  # every hook holds: the body's roll as the ladder shows it now
            self.cycle.roll = self.plan.ladder(feet, e, support, -1).z_y
        if GaitPhase.LEFT <= self.cycle.phase <= GaitPhase.RIGHT and self.stop_reason is None:
            self.mover.transfer_tick(feet, support, e)
        elif self.cycle.phase == GaitPhase.HOLD:
            self._seat_tick(feet, support, e)
        self.hold.regulate(feet, support, e)
        self._turn_j1()
        target = list(self.cycle.p_d)
        if self._planar:  # J1 held at its command (paper IV-A), the feet in those planes
            q_cmd, reachable = self._tk.inverse(target, self.cycle.q_cmd[0::3], True)
        else:
            q_cmd, reachable = self._tk.inverse(target, q_flat[0::3])
        self.cycle.q_cmd = q_cmd
        stance = [1.0 if r == LegRole.STANCE else 0.0 for r in self.cycle.role]
        e_mag = error_magnitudes(e)
        values = state_values(
            p=feet,
            p_d=target,
            e=e,
            q_cmd=q_cmd,
            s_d=support,
            E=e_mag,
            s_x=stance,
            s_z=stance,
            f_m=[0.0] * N_LEGS,
            p_ave=[0.0] * 4,
            reachable=reachable,
        )
        inner = self.inner
        self._record(np.array(values), inner.f_x1, inner.f_x2, 0.0, 0.0, 0.0)
        return self.state.q_cmd

    def _turn_j1(self) -> None:
        """The legs whose J1 turns (``align_roll``): at most ``ALIGN_STEP_RAD`` a sample
        towards the goal, their command kept in the turned plane (the planar inverse takes
        only a target's component in it); done when a leg in stance is back at its goal."""
        for leg, goal in list(self.cycle.j1_goal.items()):
            i = 3 * leg
            q1 = self.cycle.q_cmd[i]
            q1 = (
                goal
                if abs(goal - q1) <= ALIGN_STEP_RAD
                else q1 + math.copysign(ALIGN_STEP_RAD, goal - q1)
            )
            self.cycle.q_cmd[i] = q1
            self.cycle.p_d[i + 1] = self._tk.plane_y(leg, q1, self.cycle.p_d[i + 2])
            if q1 == goal and self.cycle.role[leg] == LegRole.STANCE:
                del self.cycle.j1_goal[leg]

    def _seat_tick(self, feet: Flat, support: Flat, e: Flat) -> None:
        """Phase 1: every hook that carries no load presses onto the base of its U.

        After a lift some hooks hang loose in their U's play (the previous method keeps legs 0,
        2, 4 from pressing, IV-E.1; the proposed method those it relieves). Each moves its foot
        against its supporting direction at the approach speed until the error against that
        direction rises by ``seat_error`` (the U's base met the rung) or it has moved
        ``seat_travel``. A rise proves a contact when it holds while the command stands still
        for ``press_still`` samples: a foot that lags its moving command (a servo's dead band
        and friction: 2-3 mm at the approach speed) catches up, and the press goes on. Pressed,
        the hook holds again and pins its rung along the U too (the ladder estimate of the next
        rungs). A hook that met nothing goes back onto its own rung (the moves of a transfer, to
        the same rung), one at a time. The phase lasts at least ``hold_ticks``, and until the
        presses and those moves are done.
        """
        g = self.gait
        if self.cycle.phase_tick == -1:  # the first sample of the phase
            self.cycle.slack = [0.0] * N_LEGS
            self.cycle.squeezers = self._find_squeezers(support, e)
        if self.cycle.phase_tick == -1 and g.seat_travel > 0:
            for leg in range(N_LEGS):
                i = 3 * leg
                if (
                    self.cycle.role[leg] == LegRole.STANCE
                    and math.hypot(e[i], e[i + 2]) < g.release_error
                ):
                    sx, sz = support[2 * leg], support[2 * leg + 1]
                    self.cycle.seating[leg] = [sx, sz, -(e[i] * sx + e[i + 2] * sz), 0.0, 0.0]
        for leg in list(self.cycle.seating):
            self._press_step(leg, e)
        if self.cycle.seating:
            return
        if self.stop_reason is not None:
            return
        if self.cycle.reseat:
            self.mover.move_leg(self.cycle.reseat[0], feet, support, e)
        elif self.cycle.phase_tick + 1 >= g.hold_ticks:
            self.cycle.enter(GaitPhase.LEFT)

    def _press_step(self, leg: int, e: Flat) -> None:
        """One sample of a phase-1 press (:meth:`_seat_tick`)."""
        g = self.gait
        sx, sz, base, moved, still = self.cycle.seating[leg]
        i = 3 * leg
        risen = -(e[i] * sx + e[i + 2] * sz) - base > g.seat_error
        if risen and still < g.press_still:  # stand: a rung holds the error, a lag dies out
            self.cycle.seating[leg][4] = still + 1
        elif risen:
            self.cycle.events.append(
                f"gait: leg {leg} pressed onto its rung ({moved * 1e3:.1f} mm)"
            )
            del self.cycle.seating[leg]
        elif moved >= g.seat_travel:  # (the step that passes it included)
            self.cycle.events.append(
                f"gait: leg {leg} met no rung within {moved * 1e3:.0f} mm: hooks it again"
            )
            del self.cycle.seating[leg]
            self.cycle.reseat.append(leg)
        else:
            step = self.plan.approach_step
            self.cycle.p_d[i] -= step * sx
            self.cycle.p_d[i + 2] -= step * sz
            self.cycle.seating[leg][3:] = [moved + step, 0.0]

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
            if self.cycle.role[leg] == LegRole.STANCE
            and support[2 * leg + 1] <= -0.5
            and math.hypot(e[3 * leg], e[3 * leg + 2]) > g.squeeze_error
        }
        if found:
            legs = ", ".join(str(leg) for leg in sorted(found))
            who = f"legs {legs} pull their" if len(found) > 1 else f"leg {legs} pulls its"
            self.cycle.events.append(f"gait: {who} rung against its carrier: let go")
        return found

    def _record(  # noqa: PLR0917 (one record)
        self, values: FloatArray, f_x1: float, f_x2: float, e_zsum: float, d: float, z: float
    ) -> None:
        self._state = ControllerState(
            self.cycle.tick,
            values,
            f_x1,
            f_x2,
            e_zsum,
            d,
            z,
            self.cycle.phase,
            tuple(self.cycle.role),
        )
        self.cycle.tick += 1
        self.cycle.phase_tick += 1

    # ------------------------------------------------------------ phase 5
    def _lift_step(self, q: FloatArray) -> FloatArray:
        k = self.cycle.lift_tick  # samples of the wrapped controller in this lift
        if k == 0:  # it takes over from servos holding the gait's last goals, except at the
            # climb's start, where they hold the hanging posture (as at a paper-lift's start)
            held = np.array(self.cycle.q_cmd).reshape(N_LEGS, 3) if self.cycle.tick else None
            self.inner.reset(q, held)
        self.cycle.lift_tick += 1
        sched = self.lift_schedule
        d_move = sched[k] if k < len(sched) else 0.0
        settling = k >= len(sched) - int(self.gait.settle_ticks)
        if settling and self._state is not None:
            # Finish at the height the next transfers work at: the rung the upper legs now
            # hold at the middle of the crossover window, as the hooks locate it.
            st0 = self._state
            ladder = self.plan.ladder(
                st0.p.ravel().tolist(), st0.e.ravel().tolist(), st0.s_d.ravel().tolist(), -1
            )
            lo, hi = self.hold_window_m
            top = max(self.cycle.rung[leg] for leg in range(N_LEGS) if self.cycle.upper[leg])
            off = ladder.at(top, 0.0)[1] - 0.5 * (lo + hi)
            d_move = -max(-TRIM_STEP_M, min(TRIM_STEP_M, 0.1 * off))
        q_cmd = self.inner.step(q, d_move)
        st = self.inner.state
        self.cycle.q_cmd = q_cmd.ravel().tolist()
        self.cycle.p_d = st.p_d.ravel().tolist()
        self._record(np.array(st.values), st.f_x1, st.f_x2, st.e_zsum, st.d_move, st.z_ref)
        if k + 1 >= len(sched):
            self.cycle.climbed += 1
            self.cycle.rung = [0 if u else -1 for u in self.cycle.upper]
            self.cycle.events.append(f"gait: body lifted, {self.cycle.climbed} rung(s) climbed")
            if self.cycle.climbed >= self.gait.rungs:
                self.cycle.enter(GaitPhase.DONE)
                self.stop_reason = "done"
            else:
                self.cycle.enter(GaitPhase.HOLD)
        return self.state.q_cmd

    # ------------------------------------------------------------ phases 2-4
