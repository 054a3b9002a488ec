"""The hold law (docs/gait.md#holding): while legs come and go (phases 1-4) the holding legs
keep the body where the gait needs it, in height (the crossover window), in distance (eq. (8))
and in yaw (:mod:`asterisk_logs.gait.pose`). It moves only the holding legs' commands, in the
gait's :class:`~asterisk_logs.gait.state.Cycle`."""

from __future__ import annotations

import math

from asterisk_logs.gait.params import RELIEF_GAIN
from asterisk_logs.gait.planning import Planner
from asterisk_logs.gait.pose import turn_foot, yaw_seen
from asterisk_logs.geometry import N_LEGS
from asterisk_logs.legmath import Flat
from asterisk_logs.phases import LegRole

__all__ = ["HoldLaw"]


class HoldLaw:
    """The hold law over the gait's cycle, planning with ``plan``; ``window``: the heights
    [m] of the cycle's rung in the body frame the legs can work at (lowest, highest)."""

    def __init__(self, plan: Planner, window: tuple[float, float]) -> None:
        self.plan = plan
        self.gait = plan.gait
        self.model = plan.model
        self.cycle = plan.cycle
        self.move = plan.move
        self.window = window

    def regulate(self, feet: Flat, support: Flat, e: Flat) -> None:
        """Hold the body where the gait needs it while legs come and go (phases 1-4).

        Height: the holding legs that can push up or down (their supporting direction within
        60 deg of vertical, towards the base of the U) move their feet so that the rung the
        cycle started on stays in :attr:`window` in the body frame (ladder estimate):
        their compliance lets the body sag under the load a released leg gives up, and the
        upper legs leave that rung and the lower legs reach it only in a window a few mm high
        (III-C, Fig. 3; :func:`asterisk_logs.gait.workspace.crossover_window`). They stop at
        an error of r, except in a swing that had to wait for its rung to come into reach
        (``reach_press``: the body sagged as the leg let go, and the legs that could lift it
        were past r); a servo near stall gives way all the same
        (:func:`asterisk_logs.gait.margin.spare_servos`), and the legs whose U points down
        let their pull go meanwhile (5 % of the error per sample, down to ``squeeze_error``,
        or ``release_error`` with that off), as a squeeze in phase 1 does.
        Distance: eq. (8), p_dx += K (d - p_x), on the holding legs that can push in x (their
        supporting direction within 60 deg of horizontal), only towards the base of the U (away
        from the base the hook would slide off its rung), and not beyond an x error of r.
        Yaw: with loaded hooks on both sides, each loaded holding leg turns the body back by
        ``pose_yaw`` of its yaw against the ladder per sample (:mod:`asterisk_logs.gait.pose`).
        Paused while a hook leaves or meets its rung, so the rung keeps still for it.
        """
        if LegRole.UNHOOK in self.cycle.role or LegRole.APPROACH in self.cycle.role:
            return
        g = self.gait
        limit = g.free_travel
        ladder = self.plan.ladder(feet, e, support, -1)
        sag = ladder.at(0, 0.0)[1] - self.hold_height()
        dz = -g.hold_gain_z * sag
        d = self.model.ladder.body_distance_m
        step = self.plan.approach_step
        load = [math.hypot(e[3 * k], e[3 * k + 2]) > g.release_error for k in range(N_LEGS)]
        turn = g.pose_yaw > 0 and yaw_seen(self.cycle.role, feet, load)
        past_r = bool(g.reach_press) and self.move.reach_wait and LegRole.SWING in self.cycle.role
        squeeze = max(g.squeeze_error, g.release_error)
        for leg in range(N_LEGS):
            if self.cycle.role[leg] != LegRole.STANCE or leg in self.cycle.seating:
                continue
            i = 3 * leg
            s_dx, s_dz = support[2 * leg], support[2 * leg + 1]
            loaded = load[leg]
            if leg in self.cycle.squeezers:  # lets its load go, and holds
                if loaded:
                    self.let_go(i, e)
                continue
            # A foot that carries no load moves nothing but its hook: it may take up the U's
            # play, then it stops (farther, it would drag its hook off the rung).
            if loaded:
                self.cycle.slack[leg] = 0.0
            free = limit <= 0 or self.cycle.slack[leg] < limit
            # A foot moved towards the base of its U presses the rung and moves the body; moved
            # the other way, or along the U, it would only slide its hook on the rung.
            z_room = past_r or abs(e[i + 2]) < g.hold_error_limit
            if abs(s_dz) >= 0.5 and dz * s_dz < 0 and z_room and free:
                self.cycle.p_d[i + 2] += dz
                self.cycle.slack[leg] += abs(dz)
            elif past_r and dz < 0 and s_dz <= -0.5 and math.hypot(e[i], e[i + 2]) > squeeze:
                self.let_go(i, e)  # a U that points down pulls against the lift
            # eq. (8), no faster than an approach: after a pause (a hook met its rung) the
            # distance error is whole, and one step of it would shove the body through the
            # hooks that hold it across their U (leg 0 dragged down its U at 340-345 mm)
            push = max(-step, min(step, g.hold_gain_x * (d - feet[i])))
            if abs(s_dx) >= 0.5 and push * s_dx < 0 and abs(e[i]) < g.hold_error_limit and free:
                self.cycle.p_d[i] += push
                self.cycle.slack[leg] += abs(push)
            if turn and loaded:
                dx = -g.pose_yaw * ladder.x_y * feet[i + 1]
                turn_foot(self.cycle.p_d, leg, (s_dx, s_dz), dx)

    def let_go(self, i: int, e: Flat) -> None:
        """The command of the leg at ``i`` (3 x leg) follows its foot by ``RELIEF_GAIN`` of
        its error: the leg lets its load go."""
        self.cycle.p_d[i] -= RELIEF_GAIN * e[i]
        self.cycle.p_d[i + 2] -= RELIEF_GAIN * e[i + 2]

    def hold_height(self) -> float:
        """Height of the cycle's rung to hold: the middle of the window, or, while an upper leg
        gets ready to leave that rung (it reaches down to it), 1 mm from the window's top, and
        while a lower leg goes to it (it reaches up), 1 mm from the bottom."""
        lo, hi = self.window
        for leg, role in enumerate(self.cycle.role):
            if role in (LegRole.UNLOAD, LegRole.UNHOOK) and self.cycle.upper[leg]:
                return hi - 0.001
            if role in (LegRole.SWING, LegRole.APPROACH) and not self.cycle.upper[leg]:
                return lo + 0.001
        return 0.5 * (lo + hi)
