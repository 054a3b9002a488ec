"""Moving one leg to its next rung (paper III-B phases 2-4): the roles unload, unhook,
swing and approach of :class:`asterisk_logs.gait.climb.ClimbGait`, one sample at a time.
Where the leg goes (the ladder, the swing path) is planned in
:mod:`asterisk_logs.gait.planning`; the approach onto the rung is
:mod:`asterisk_logs.gait.approach`. What it moves is the gait's
:class:`~asterisk_logs.gait.state.Cycle` and :class:`~asterisk_logs.gait.state.Move`."""

from __future__ import annotations

import math

from asterisk_logs.gait.approach import Approach
from asterisk_logs.gait.params import (
    CHANNEL_M,
    MIN_BEND_RAD,
    PAIRS,
    RISE_TICKS,
    SETTLE_TICKS,
    SWING_REPLANS,
    UNHOOK_SHIFTS,
)
from asterisk_logs.gait.planning import Planner
from asterisk_logs.gait.state import Point
from asterisk_logs.legmath import Flat
from asterisk_logs.phases import GaitPhase, LegRole

__all__ = ["LegTransfer"]


class LegTransfer:
    """Moves one leg at a time (module docstring), planning with ``plan``."""

    def __init__(self, plan: Planner) -> None:
        self.plan = plan
        self.gait = plan.gait
        self.cycle = plan.cycle
        self.move = plan.move
        self.approach_step = plan.approach_step
        self.approach = Approach(plan)

    def transfer_tick(self, feet: Flat, support: Flat, e: Flat) -> None:
        pair = PAIRS[self.cycle.phase - 1]
        if self.cycle.pair_at >= len(pair):
            if not self.cycle.j1_goal:  # (else a leg still turns back into its plane)
                last = self.cycle.phase == GaitPhase.RIGHT
                self.cycle.enter(GaitPhase.LIFT if last else GaitPhase(self.cycle.phase + 1))
            return
        self.move_leg(pair[self.cycle.pair_at], feet, support, e)

    def move_leg(self, leg: int, feet: Flat, support: Flat, e: Flat) -> None:
        """One sample of the leg's move (to its next rung, or back onto its own in phase 1's
        reseat)."""
        role = self.cycle.role[leg]
        g = self.gait
        i = 3 * leg
        err = math.sqrt(e[i] ** 2 + e[i + 2] ** 2)
        self.move.sub_tick += 1
        if role == LegRole.STANCE:
            self.cycle.squeezers.discard(leg)
            self.move.j1_home = self.cycle.q_cmd[i]
            self.plan.align_j1(leg, feet, e, support)
            self.cycle.role[leg] = LegRole.UNLOAD
            self.move.sub_tick = 0
            self.move.quiet = 0
            self.move.strikes = 0
            self.move.reach_wait = False
            self.move.catch_side = 1.0
            self.move.catch_base = 0.0
        elif role == LegRole.UNLOAD:
            self._unload_tick(leg, feet, err)
        elif role == LegRole.UNHOOK:
            self._unhook_tick(leg, feet, e, support, err)
        elif role == LegRole.SWING:
            if self.move.replan:
                self.plan.plan_swing(leg, feet, e, support)
            elif err > g.caught_error:
                self._struck(leg, feet, e, support, err)
            else:
                self.plan.track_swing(leg, feet, e, support)
                if not self.plan.follow(leg):
                    self.plan.plan_approach(leg, feet, e, support)
        elif role == LegRole.APPROACH:
            self.approach.tick(leg, e)

    def _struck(self, leg: int, feet: Flat, e: Flat, support: Flat, err: float) -> None:
        """A swinging hook met something (the body moved since the plan): it stops where its
        foot is, the rungs are located again, and the swing is planned anew from there."""
        what = f"leg {leg} struck something while swinging (E {err * 1e3:.1f} mm)"
        if self.move.strikes >= SWING_REPLANS:
            self.cycle.fault(what)
            return
        self.move.strikes += 1
        self.move.sub_tick = 0  # the replan's wait for a reachable rung starts now
        self.cycle.events.append(f"gait: {what}: stops and plans again from there")
        i = 3 * leg
        self.cycle.set_foot(leg, (feet[i], feet[i + 2]))
        ladder = self.plan.ladder(feet, e, support, leg)
        self.move.rung_point = ladder.at(self.cycle.rung[leg], feet[i + 1])
        self.move.path = []
        self.move.replan = True

    def _unload_tick(self, leg: int, feet: Flat, err: float) -> None:
        """The command follows the measured foot until the servo's error (its load) is gone."""
        g = self.gait
        i = 3 * leg
        for j in (i, i + 2):
            self.cycle.p_d[j] += g.unload_gain * (feet[j] - self.cycle.p_d[j])
        # A nearly straight leg carries weight with hardly any servo error (the load runs
        # along the leg): the foot also rises off the rung's top, ``unload_rise`` in all.
        if self.move.sub_tick <= RISE_TICKS:
            self.cycle.p_d[i + 2] += g.unload_rise / RISE_TICKS
        self.move.quiet = self.move.quiet + 1 if err < g.release_error else 0
        if self.move.quiet >= 3 and self.move.sub_tick >= g.unload_ticks:
            self.cycle.events.append(f"gait: leg {leg} released (E {err * 1e3:.1f} mm)")
            self.move.s = 0.0
            self.move.sub_tick = 0
            self.move.unhook_try = 0
            self.move.backing = False
            self.cycle.role[leg] = LegRole.UNHOOK
        elif self.move.sub_tick > g.timeout_ticks:
            self.cycle.fault(f"leg {leg} did not release (E stays {err * 1e3:.1f} mm)")

    def _unhook_tick(self, leg: int, feet: Flat, e: Flat, support: Flat, err: float) -> None:
        """Out of the U along its axis; a hook that catches backs in and tries again aside.

        The rung sits across the U at the hook's centre (the U pins it there) and along the
        U's channel, where an unloaded hook lets it drift, where the other hooks put it. The
        command is trimmed across the U so that the measured hook centre stays in line with
        the rung (the leg's own weight sags the foot as it reaches out). A hook whose error
        reaches ``caught_error`` is held by a prong's tip: it moves back in and leaves again
        with the U shifted across by 1, then 2 ``hook_play`` towards the side its error across
        the U pointed to at the first catch (where the rung holds it), then by 1 and 2 to the
        other side (:data:`~asterisk_logs.gait.params.UNHOOK_SHIFTS`).
        """
        g = self.gait
        i = 3 * leg
        sx, sz = support[2 * leg], support[2 * leg + 1]
        if self.move.sub_tick <= SETTLE_TICKS:  # the body comes to rest, the hook stays
            self._unhook_start(leg, feet, e, support)
            return
        rx, rz = self.move.rung_point
        if self.move.backing:  # back into the U the way the exit came, to try aside
            if self.move.trail:
                self.cycle.set_foot(leg, self.move.trail.pop())
                return
            self.move.backing = False
            self.move.unhook_try += 1
            self.move.sub_tick = 0
            return
        if err > g.caught_error:
            if self.move.unhook_try + 1 >= len(UNHOOK_SHIFTS):
                self.cycle.fault(f"leg {leg} caught on its rung while unhooking, on every try")
            else:
                if self.move.unhook_try == 0:
                    # The rung holds the hook back from the side it lies on: the error across
                    # the U points to it, and the next try leaves with the U shifted that way.
                    across = e[i] * -sz + e[i + 2] * sx - self.move.catch_base
                    self.move.catch_side = 1.0 if across >= 0 else -1.0
                side = "the other side" if UNHOOK_SHIFTS[self.move.unhook_try + 1] < 0 else "aside"
                self.cycle.events.append(
                    f"gait: leg {leg} caught on its rung: backs in, tries {side}"
                )
                self.move.backing = True
            return
        self.move.trim += g.unload_gain * ((rx - feet[i]) * -sz + (rz - feet[i + 2]) * sx)
        aim = (rx - self.move.trim * sz, rz + self.move.trim * sx)
        s_next = min(self.move.s + self.approach_step, g.clearance)
        point = self.plan.hook_point(leg, aim, s_next)
        bend = min(MIN_BEND_RAD, abs(self.cycle.q_cmd[i + 2]))  # no straighter than now
        if point is not None and not self.plan.reachable(leg, point, bend):
            point = None  # a compliant servo cannot push a nearly straight leg further out
        if point is None and s_next > self.move.s:
            point, s_next = self._edge_exit(leg, (sx, sz), bend)
        if point is not None and s_next > self.move.s:
            self.move.s = s_next
            self.move.trail.append((self.cycle.p_d[i], self.cycle.p_d[i + 2]))
            self.cycle.set_foot(leg, point)
        elif self.move.s >= g.min_clearance:
            self.plan.plan_swing(leg, feet, e, support)
        else:
            self.cycle.fault(f"leg {leg} cannot leave its rung: no exit within reach")

    def _unhook_start(self, leg: int, feet: Flat, e: Flat, support: Flat) -> None:
        """Where the rung is in the U at the start of this try (the first: from the ladder)."""
        g = self.gait
        i = 3 * leg
        sx, sz = support[2 * leg], support[2 * leg + 1]
        if self.move.unhook_try == 0:
            # The error across the U while the hook rests (the leg's own sag): a catch is
            # read against it.
            self.move.catch_base = e[i] * -sz + e[i + 2] * sx
            est = self.plan.ladder(feet, e, support, leg).at(self.cycle.rung[leg], feet[i + 1])
            along = (est[0] - feet[i]) * sx + (est[1] - feet[i + 2]) * sz
            along = min(max(along, -CHANNEL_M), g.hook_play)  # inside the U
            self.move.exit_base = (feet[i] + along * sx, feet[i + 2] + along * sz)
            self.move.s0 = -along  # the exit starts where the hook is
        off = UNHOOK_SHIFTS[self.move.unhook_try] * g.hook_play * self.move.catch_side
        bx, bz = self.move.exit_base
        self.move.rung_point = (bx - off * sz, bz + off * sx)
        self.move.s = self.move.s0
        self.move.trim = 0.0
        self.move.trail = []

    def _edge_exit(self, leg: int, axis: Point, bend: float) -> tuple[Point | None, float]:
        """At the edge of the workspace (a stretched leg): one step out of the U at up to
        40 deg off its ``axis``, the turn nearest the axis the leg reaches; (None, s) if none."""
        i = 3 * leg
        sx, sz = axis
        here = (self.cycle.p_d[i], self.cycle.p_d[i + 2])
        step = self.approach_step
        for turn in (0.35, -0.35, 0.7, -0.7):
            c, sn = math.cos(turn), math.sin(turn)
            cand = (here[0] + step * (c * sx - sn * sz), here[1] + step * (sn * sx + c * sz))
            if self.plan.reachable(leg, cand, bend):
                return cand, self.move.s + step * c
        return None, self.move.s
