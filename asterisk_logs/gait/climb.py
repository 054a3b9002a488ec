"""The ladder-climbing gait of paper III-B as a controller: phases 1-5, repeated.

:class:`ClimbGait` wraps a force-distribution controller (proposed, previous, or a user's
subclass) and offers the same Controller interface, so the loop, the recorder and replay drive
it unchanged. It starts hooked as before a lift (the posture of paper IV-D) with phase 5, then
repeats the cycle until ``rungs`` lifts are done. Per cycle, from the posture at the end of a
lift (the upper legs 5, 0, 1 on the rung at the body centre, the lower legs 2, 3, 4 one spacing
below):

1. ``hold``: every leg holds its command (the servos' compliance carries the robot);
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

import itertools
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from asterisk_logs.backend import CONTROL_PERIOD_NS
from asterisk_logs.controllers.base import ControllerParams, param
from asterisk_logs.controllers.footspace import FootSpaceController
from asterisk_logs.controllers.previous import ThreeLegController
from asterisk_logs.controllers.state import ControllerState
from asterisk_logs.errors import ParameterError
from asterisk_logs.gait.swing import LadderEstimate, locate_ladder, sample_path, swing_waypoints
from asterisk_logs.gait.workspace import crossover_window
from asterisk_logs.geometry import N_LEGS, UPPER_LEGS
from asterisk_logs.kinematics import FloatArray, kinematics
from asterisk_logs.legmath import Flat

__all__ = ["PAIRS", "PHASES", "ROLES", "ClimbGait", "GaitParams"]

#: Phase names (the log's /controller/state ``phase`` indexes them).
PHASES = ("hold", "left", "mid", "right", "lift", "done")
#: Per-leg roles (the log's ``role`` codes index them).
ROLES = ("stance", "unload", "unhook", "swing", "approach")
#: The legs of phases 2-4, upper leg first.
PAIRS = ((1, 2), (0, 3), (5, 4))
_HOLD, _LIFT, _DONE = 0, 4, 5
_STANCE, _UNLOAD, _UNHOOK, _SWING, _APPROACH = range(5)
_OURS = "ours (gait design, docs/gait.md)"
#: Farthest the rung of a released hook is taken to lie from the hook's centre towards the
#: U's mouth [m] (about half the prongs' length past the rung axis).
_CHANNEL_M = 0.008
#: Largest body motion per sample while the lift settles onto the transfer height [m].
_TRIM_STEP_M = 0.0005
#: Knee bend [rad] an unhooking leg keeps (or the bend it has, if less): 15 deg.
_MIN_BEND_RAD = 0.26
#: Samples over which a released foot rises by ``unload_rise``.
_RISE_TICKS = 20
#: Tries to unhook a leg: in line with the rung, then the U's play to either side.
_UNHOOK_TRIES = 3
#: Samples a hook presses on after first contact, to prove it is the U's base (~3 mm).
_PRESS_TICKS = 5
#: Samples a leg waits, released or at its approach point, before its hook moves near a rung.
_SETTLE_TICKS = 10
#: Paper IV-D: d_move of the proposed method during the lift [m per sample].
LIFT_STEP_M = -0.001
#: Paper IV-E.2: the previous method's reference speed [m/s].
PREVIOUS_SPEED_M_S = 0.067


@dataclass(frozen=True)
class GaitParams(ControllerParams):
    """Parameters of the climbing gait (units and sources with each)."""

    rungs: float = param(3, "1", "the user: body lifts (rungs climbed) before the gait ends")
    swing_speed: float = param(0.15, "m/s", _OURS + ": foot speed while swinging")
    approach_speed: float = param(
        0.04, "m/s", _OURS + ": foot speed out of and onto the rung (the servo lags < 1 mm)"
    )
    clearance: float = param(
        0.030,
        "m",
        _OURS + ": exit and approach distance from the rung along s_d (the U is 29 mm deep)",
    )
    min_clearance: float = param(
        0.021, "m", _OURS + ": the rung clears the hook's prong tips (3 + 6.35 + 9.85 mm)"
    )
    side_clearance: float = param(
        0.036,
        "m",
        _OURS + ": hook centre to rung axis when passing a rung (the prongs reach 15 mm, the "
        "rung 6 mm, 15 mm to spare for the rung estimate)",
    )
    hook_play: float = param(
        0.0025,
        "m",
        "estimate: the U's play around the rung (sim.mjcf.HookShape.gap_m); measure it on the "
        "robot's hooks",
    )
    release_error: float = param(0.002, "m", _OURS + ": E below this = the leg carries no load")
    seat_error: float = param(
        0.003, "m", _OURS + ": rise of the error against the approach = the hook met its rung"
    )
    caught_error: float = param(
        0.008, "m", _OURS + ": error while unhooking that means the hook is caught"
    )
    overshoot: float = param(0.015, "m", _OURS + ": approach this far past the rung estimate")
    seat_depth: float = param(
        0.007,
        "m",
        _OURS + ": contact farther out than this from the rung estimate is a prong's tip "
        "striking the rung (the prongs reach 11 mm past the rung axis), not the U's base",
    )
    search_step: float = param(
        0.0035,
        "m",
        _OURS + ": lateral step between approach tries (the U's mouth is 2 hook_play = 5 mm)",
    )
    tries: float = param(
        15, "1", _OURS + ": approach tries per leg before the gait stops (+-14 mm)"
    )
    unload_gain: float = param(0.2, "1", _OURS + ": per sample, command -> measured foot")
    unload_rise: float = param(
        0.003, "m", _OURS + ": the released foot rises this much relative to the body"
    )
    unload_ticks: float = param(
        40, "samples", _OURS + ": shortest unload; the holding legs square the body meanwhile"
    )
    hold_gain_x: float = param(
        0.1, "1", "paper eq. (8) gain K1x (IV-D), on the holding legs in phases 1-4"
    )
    hold_gain_z: float = param(
        0.05, "1", _OURS + ": per sample, body height back to h on the holding legs, phases 1-4"
    )
    hold_error_limit: float = param(
        0.020, "m", "paper r (IV-D): a holding leg stops pushing in x at this error"
    )
    hold_ticks: float = param(30, "samples", _OURS + ": phase 1 length")
    still_ticks: float = param(200, "samples", "paper IV-D: d_move = 0 for 200 samples first")
    settle_ticks: float = param(
        60,
        "samples",
        _OURS + ": after the lift, the body settles onto the transfer height (<= 0.5 mm/sample)",
    )
    timeout_ticks: float = param(400, "samples", _OURS + ": longest unload or approach")

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.rungs < 1 or self.rungs != int(self.rungs):
            raise ParameterError(f"rungs = {self.rungs}", "give a whole number of rungs >= 1")
        if not 0 < self.min_clearance <= self.clearance:
            raise ParameterError(
                f"min_clearance {self.min_clearance} m, clearance {self.clearance} m",
                "give 0 < min_clearance <= clearance",
            )
        for name in ("swing_speed", "approach_speed", "side_clearance", "seat_error"):
            if getattr(self, name) <= 0:
                raise ParameterError(f"{name} = {getattr(self, name)}", "give a positive value")


class ClimbGait:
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
        dt = CONTROL_PERIOD_NS * 1e-9
        self._swing_step = self.gait.swing_speed * dt
        self._approach_step = self.gait.approach_speed * dt
        step = LIFT_STEP_M
        if isinstance(inner, ThreeLegController):
            step = -PREVIOUS_SPEED_M_S * dt
        self.lift_schedule = _lift_schedule(self.model.ladder.rung_spacing_m, step, self.gait)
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
        self._rung_point = (0.0, 0.0)
        self._aim = (0.0, 0.0)
        self._s = 0.0
        self._tries = 0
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
        elif self._phase == _HOLD and self._phase_tick + 1 >= self.gait.hold_ticks:
            self._enter(1)
        self._regulate(feet, support, e)
        target = list(self._p_d)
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
        60 deg of vertical, towards the base of the U) move their feet so that the rung the cycle started
        on stays in :attr:`hold_window_m` in the body frame, as the ladder estimate sees it:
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
        ladder = self._ladder(feet, e, support, -1)
        sag = ladder.at(0, 0.0)[1] - self._hold_height()
        dz = -g.hold_gain_z * sag
        d = self.model.ladder.body_distance_m
        for leg in range(N_LEGS):
            if self._role[leg] != _STANCE:
                continue
            i = 3 * leg
            s_dx, s_dz = support[2 * leg], support[2 * leg + 1]
            # A foot moved towards the base of its U presses the rung and moves the body; moved
            # the other way, or along the U, it would only slide its hook on the rung.
            if abs(s_dz) >= 0.5 and dz * s_dz < 0 and abs(e[i + 2]) < g.hold_error_limit:
                self._p_d[i + 2] += dz
            push = d - feet[i]
            if abs(s_dx) >= 0.5 and push * s_dx < 0 and abs(e[i]) < g.hold_error_limit:
                self._p_d[i] += g.hold_gain_x * push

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

    def _fault(self, text: str) -> None:
        self.stop_reason = f"gait fault: {text}"
        self.events.append(self.stop_reason)
        self._role = [_STANCE] * N_LEGS  # everything holds where it is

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
    def _transfer_tick(self, feet: Flat, support: Flat, e: Flat) -> None:
        pair = PAIRS[self._phase - 1]
        if self._pair_at >= len(pair):
            self._enter(_LIFT if self._phase == 3 else self._phase + 1)
            return
        leg = pair[self._pair_at]
        role = self._role[leg]
        g = self.gait
        i = 3 * leg
        err = math.sqrt(e[i] ** 2 + e[i + 2] ** 2)
        self._sub_tick += 1
        if role == _STANCE:
            self._role[leg] = _UNLOAD
            self._sub_tick = 0
            self._quiet = 0
        elif role == _UNLOAD:
            for j in (i, i + 2):
                self._p_d[j] += g.unload_gain * (feet[j] - self._p_d[j])
            # A nearly straight leg carries weight with hardly any servo error (the load runs
            # along the leg): the foot also rises off the rung's top, ``unload_rise`` in all.
            if self._sub_tick <= _RISE_TICKS:
                self._p_d[i + 2] += g.unload_rise / _RISE_TICKS
            self._quiet = self._quiet + 1 if err < g.release_error else 0
            if self._quiet >= 3 and self._sub_tick >= g.unload_ticks:
                self.events.append(f"gait: leg {leg} released (E {err * 1e3:.1f} mm)")
                self._s = 0.0
                self._sub_tick = 0
                self._unhook_try = 0
                self._backing = False
                self._role[leg] = _UNHOOK
            elif self._sub_tick > g.timeout_ticks:
                self._fault(f"leg {leg} did not release (E stays {err * 1e3:.1f} mm)")
        elif role == _UNHOOK:
            self._unhook_tick(leg, feet, e, support, err)
        elif role == _SWING:
            if self._replan:
                self._plan_swing(leg, feet, e, support)
            elif err > g.caught_error:
                self._fault(f"leg {leg} struck something while swinging (E {err * 1e3:.1f} mm)")
            elif not self._follow(leg):
                self._plan_approach(leg, feet, e, support)
        elif role == _APPROACH:
            self._approach_tick(leg, e)

    def _unhook_tick(self, leg: int, feet: Flat, e: Flat, support: Flat, err: float) -> None:
        """Out of the U along its axis; a hook that catches backs in and tries again aside.

        The rung sits across the U at the hook's centre (the U pins it there) and along the
        U's channel, where an unloaded hook lets it drift, where the other hooks put it. The
        command is trimmed across the U so that the measured hook centre stays in line with
        the rung (the leg's own weight sags the foot as it reaches out). A hook whose error
        reaches ``caught_error`` rubs a prong on the rung: it moves back in and leaves again
        ``hook_play`` to one side, then to the other.
        """
        g = self.gait
        i = 3 * leg
        sx, sz = support[2 * leg], support[2 * leg + 1]
        if self._sub_tick <= _SETTLE_TICKS:  # the body comes to rest, the hook stays
            if self._unhook_try == 0:
                est = self._ladder(feet, e, support, leg).at(self._rung[leg], feet[i + 1])
                along = (est[0] - feet[i]) * sx + (est[1] - feet[i + 2]) * sz
                along = min(max(along, -_CHANNEL_M), g.hook_play)  # inside the U
                self._exit_base = (feet[i] + along * sx, feet[i + 2] + along * sz)
                self._s0 = -along  # the exit starts where the hook is
            off = (0.0, g.hook_play, -g.hook_play)[self._unhook_try]
            bx, bz = self._exit_base
            self._rung_point = (bx - off * sz, bz + off * sx)
            self._s = self._s0
            self._trim = 0.0
            return
        rx, rz = self._rung_point
        if self._backing:  # back into the U, to try aside
            s_next = self._s - self._approach_step
            point = self._hook_point(leg, self._rung_point, max(s_next, self._s0))
            if s_next > self._s0 and point is not None:
                self._s = s_next
                self._set_foot(leg, point)
                return
            self._backing = False
            self._unhook_try += 1
            self._sub_tick = 0
            return
        if err > g.caught_error:
            if self._unhook_try + 1 >= _UNHOOK_TRIES:
                self._fault(f"leg {leg} caught on its rung while unhooking, on every try")
            else:
                self.events.append(f"gait: leg {leg} caught on its rung: backs in, tries aside")
                self._backing = True
            return
        self._trim += g.unload_gain * ((rx - feet[i]) * -sz + (rz - feet[i + 2]) * sx)
        aim = (rx - self._trim * sz, rz + self._trim * sx)
        s_next = min(self._s + self._approach_step, g.clearance)
        point = self._hook_point(leg, aim, s_next)
        bend = min(_MIN_BEND_RAD, abs(self._q_cmd[i + 2]))  # no straighter than now
        if point is not None and not self._reachable(leg, point, bend):
            point = None  # a compliant servo cannot push a nearly straight leg further out
        if point is None and s_next > self._s:
            # At the edge of the workspace (a stretched leg): out of the U at up to 40 deg
            # off its axis, the turn nearest the axis the leg reaches.
            here = (self._p_d[i], self._p_d[i + 2])
            step = self._approach_step
            for turn in (0.35, -0.35, 0.7, -0.7):
                c, sn = math.cos(turn), math.sin(turn)
                cand = (here[0] + step * (c * sx - sn * sz), here[1] + step * (sn * sx + c * sz))
                if self._reachable(leg, cand, bend):
                    point, s_next = cand, self._s + step * c
                    break
        if point is not None and s_next > self._s:
            self._s = s_next
            self._set_foot(leg, point)
        elif self._s >= g.min_clearance:
            self._plan_swing(leg, feet, e, support)
        else:
            self._fault(f"leg {leg} cannot leave its rung: no exit within reach")

    def _approach_tick(self, leg: int, e: Flat) -> None:
        """Guarded move onto the rung; a prong striking it, or no contact, is retried aside.

        Seated: the error against the approach rises by ``seat_error`` within ``seat_depth`` of
        the rung estimate (the U's base met the rung). A rung met off-centre slides along a
        prong's rounded tip into the U's mouth while the leg pushes on (the servo's compliance
        lets the hook move aside). A tip that stands on the rung (the error against the
        approach reaches ``caught_error``) ends the try, and so does a try that meets nothing:
        the hook backs off and aims again ``search_step`` aside, alternately on either side of
        the estimate and farther each time (0, +1, -1, +2, ... steps), the first way being
        the one the first strike pushed the foot towards.
        """
        g = self.gait
        i = 3 * leg
        ax, az = self._approach_dir
        tx, tz = -az, ax  # across the approach, in the leg plane
        if self._path:  # moving to the next try's start
            self._follow(leg)
            self._sub_tick = 0
            return
        against = -(e[i] * ax + e[i + 2] * az)  # the rung holds the hook back along -s_t
        across = e[i] * tx + e[i + 2] * tz
        if self._sub_tick <= _SETTLE_TICKS:  # the move's lag dies out, then the baselines
            self._baseline = against
            self._baseline_across = across
            return
        if self._retract:
            s_next = self._s + self._approach_step
            point = self._hook_point(leg, self._aim, s_next)
            if s_next < g.clearance and point is not None:
                self._s = s_next
                self._set_foot(leg, point)
                return
            self._retract = False
            start = None
            while start is None and self._tries + 1 < g_max_tries(g):
                self._tries += 1
                k = (self._tries + 1) // 2 * (1 if self._tries % 2 else -1)  # +1 -1 +2 ...
                off = k * g.search_step * self._shift
                self._aim = (self._rung_point[0] + off * tx, self._rung_point[1] + off * tz)
                start = self._hook_point(leg, self._aim, self._s)  # None: out of reach
            if start is None:
                self._fault(f"leg {leg} found no rung within reach")
                return
            here = (self._p_d[i], self._p_d[i + 2])
            self._path = sample_path([here, start], self._approach_step)[1:]
            return
        pressed = against - self._baseline
        if pressed > g.caught_error and not self._press:  # a prong's tip stands on the rung
            if not self._tries:  # the tip pushed the foot across, towards the rung's side
                self._shift = -1.0 if across >= self._baseline_across else 1.0
            self._retry(leg, f"struck the rung with a prong {self._s * 1e3:.0f} mm out")
            return
        # Contact near the rung estimate is the U's base; farther out the rung is still
        # sliding along a prong's rounded tip into the mouth: go on pushing. A contact is
        # proven by pressing on: the base holds firm, the outside of a prong slides off.
        if self._press == 0 and pressed > g.seat_error and self._s <= g.seat_depth:
            self._press = 1
            self._press_across = across
        elif self._press:
            self._press += 1
        if self._press > _PRESS_TICKS:
            slid = across - self._press_across
            if abs(slid) > 2.0 * g.hook_play or pressed < g.seat_error + 0.001:
                self._press = 0
                self._retry(leg, f"met something that gave way ({slid * 1e3:+.1f} mm across)")
                return
            self.events.append(
                f"gait: leg {leg} seated on rung {self._rung[leg]:+d} "
                f"(try {self._tries + 1}, error {against * 1e3:.1f} mm)"
            )
            self._role[leg] = _STANCE
            self._press = 0
            self._pair_at += 1
            # It holds the goals of its last command (pressed onto the rung).
            self._p_d[i : i + 3] = self._tk.foot(leg, self._q_cmd)
            return
        s_next = self._s - self._approach_step
        point = self._hook_point(leg, self._aim, s_next)
        if s_next < -g.overshoot or point is None:
            self._retry(leg, "found no rung")
            return
        self._s = s_next
        self._set_foot(leg, point)
        self._approach_dir = self._posture_support(leg, point)

    def _retry(self, leg: int, what: str) -> None:
        if self._tries + 1 >= g_max_tries(self.gait):
            self._fault(f"leg {leg} {what} on every try")
            return
        self.events.append(f"gait: leg {leg} {what}: backs off and tries aside")
        self._retract = True

    def _set_foot(self, leg: int, point: tuple[float, float]) -> None:
        self._p_d[3 * leg] = point[0]
        self._p_d[3 * leg + 2] = point[1]

    def _reached(self, leg: int, point: tuple[float, float] | None) -> tuple[float, float]:
        """The foot the leg reaches for ``point`` (the IK clamps it into the workspace)."""
        assert point is not None
        targets = list(self._p_d)
        targets[3 * leg] = point[0]
        targets[3 * leg + 2] = point[1]
        q, _ = self._tk.inverse(targets, self._q_cmd[0::3])
        foot = self._tk.foot(leg, q)
        return foot[0], foot[2]

    def _hook_point(
        self, leg: int, rung: tuple[float, float], s: float, only_reachable: bool = True
    ) -> tuple[float, float] | None:
        """The foot placing the rung ``s`` out of the hook along its opening, or None.

        The hook turns with the tibia as the foot moves, so the point is the fixed point of
        p = rung + s·s_d(p): the rung then slides straight along the U, never across it.
        None if that foot position is out of reach.
        """
        p = rung
        for _ in range(4):
            sx, sz = self._posture_support(leg, p)
            p = (rung[0] + s * sx, rung[1] + s * sz)
        return p if not only_reachable or self._reachable(leg, p) else None

    def _follow(self, leg: int) -> bool:
        """Move the leg's command one sample along its path; False when the path is done."""
        if not self._path:
            return False
        x, z = self._path.pop(0)
        self._p_d[3 * leg] = x
        self._p_d[3 * leg + 2] = z
        return True

    def _ladder(self, feet: Flat, e: Flat, support: Flat, exclude: int) -> LadderEstimate:
        """The ladder located from the hooks of the legs in stance (relative rung indices).

        A loaded holding hook (E above ``release_error``) pins its rung across its U (weight 1,
        within ``hook_play``), an unloaded one less surely (0.1: it may have drifted off); a hook
        whose error presses the rung onto the base of its U (E above ``release_error``, along
        -s_d) pins it along the U too, ``hook_play`` out from the centre (1); otherwise weakly
        (0.01: the rung may sit anywhere in the U's channel).
        """
        seated = []
        for leg in range(N_LEGS):
            if leg == exclude or self._role[leg] != _STANCE:
                continue
            i = 3 * leg
            ex, ez = e[i], e[i + 2]
            sx, sz = support[2 * leg], support[2 * leg + 1]
            err = math.hypot(ex, ez)
            on_base = err > self.gait.release_error and -(ex * sx + ez * sz) > 0.8 * err
            foot = (feet[i], feet[i + 1], feet[i + 2], self._rung[leg])
            play = self.gait.hook_play
            loaded = err > self.gait.release_error
            seated.append((*foot, -sz, sx, 0.0, 1.0 if loaded else 0.1))
            seated.append((*foot, sx, sz, play if on_base else -play, 1.0 if on_base else 0.01))
        return locate_ladder(seated, self.model.ladder.rung_spacing_m)

    def _target(self, leg: int, feet: Flat, e: Flat, support: Flat) -> tuple[float, float]:
        """(x, z) of the hook centre seated on the leg's next rung, at the leg's y."""
        return self._ladder(feet, e, support, leg).at(self._rung[leg] + 1, feet[3 * leg + 1])

    def _posture_support(self, leg: int, point: tuple[float, float]) -> tuple[float, float]:
        """Supporting direction (x, z) of the leg with its foot at ``point``."""
        targets = list(self._p_d)
        targets[3 * leg] = point[0]
        targets[3 * leg + 2] = point[1]
        q, _ = self._tk.inverse(targets, self._q_cmd[0::3])
        _, support = self._tk.forward(q)
        return support[2 * leg], support[2 * leg + 1]

    def _reachable(self, leg: int, point: tuple[float, float], bend: float = 0.0) -> bool:
        """The leg reaches ``point`` (with its knee bent at least ``bend`` [rad])."""
        targets = list(self._p_d)
        targets[3 * leg] = point[0]
        targets[3 * leg + 2] = point[1]
        q, ok = self._tk.inverse(targets, self._q_cmd[0::3])
        return ok[leg] == 1.0 and abs(q[3 * leg + 2]) >= bend

    def _plan_swing(self, leg: int, feet: Flat, e: Flat, support: Flat) -> None:
        target = self._target(leg, feet, e, support)
        c = self.gait.clearance
        while (ap := self._hook_point(leg, target, c)) is None and c > self.gait.min_clearance:
            c -= 0.003
        if ap is None:
            # Wait where the hook is: the holding legs bring the body to the height this leg
            # works at (_hold_height) meanwhile.
            if self._role[leg] != _SWING:
                self._role[leg] = _SWING
                self._sub_tick = 0
            self._path = []
            self._replan = True
            if self._sub_tick > self.gait.timeout_ticks:
                self._fault(f"leg {leg}: the next rung stays out of reach")
            return
        self._replan = False
        here = (self._p_d[3 * leg], self._p_d[3 * leg + 2])
        between = 0.5 * (self._rung_point[1] + target[1])
        rungs = (self._rung_point, target)
        # The natural sides, then in front, then behind; wide of the rungs if the leg reaches.
        # The path comes in ``side_clearance`` / 2 farther out than the approach point, then
        # moves straight onto it along the U: the hook's prongs pass well clear of the rung.
        side_c = self.gait.side_clearance
        far = self._hook_point(leg, target, c + 0.5 * side_c)
        entry = [far, ap] if far is not None else [ap]
        for clear, free in itertools.product((1.25, 1.0, 0.8), (0.0, -1.0, 1.0)):
            pts = swing_waypoints(here, entry[0], rungs, between, clear * side_c, free)
            pts += entry[1:]
            if all(self._reachable(leg, p) for p in sample_path(pts, 0.01)):
                break
        else:
            self._fault(f"leg {leg}: no swing path to the next rung within reach")
            return
        self._path = sample_path(pts, self._swing_step)[1:]
        self._s = c
        self._role[leg] = _SWING

    def _plan_approach(self, leg: int, feet: Flat, e: Flat, support: Flat) -> None:
        # The rung located again: the body has moved while the leg swung.
        self._rung_point = self._target(leg, feet, e, support)
        sx, sz = self._posture_support(leg, self._rung_point)
        self._approach_dir = (sx, sz)
        self._aim = self._rung_point
        self._tries = 0
        self._shift = 1.0
        self._press = 0
        self._retract = False
        self._rung[leg] += 1
        self._role[leg] = _APPROACH
        self._sub_tick = 0


def g_max_tries(g: GaitParams) -> int:
    """Approach tries per leg."""
    return max(1, int(g.tries))


def _lift_schedule(spacing_m: float, step_m: float, g: GaitParams) -> tuple[float, ...]:
    """d_move of phase 5: still samples, the lift of one spacing at ``step_m``, settling."""
    full = int(spacing_m // -step_m)
    rest = spacing_m - full * -step_m
    moves = [step_m] * full + ([-rest] if rest > 1e-12 else [])
    return (0.0,) * int(g.still_ticks) + tuple(moves) + (0.0,) * int(g.settle_ticks)
