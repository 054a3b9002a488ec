"""Where a moving leg goes: the ladder located from the other legs' hooks, reachable hook
points, and the swing and approach plans of :class:`asterisk_logs.gait.transfer.LegTransfer`.
What it reads and plans into is the gait's :class:`~asterisk_logs.gait.state.Cycle` and
:class:`~asterisk_logs.gait.state.Move`."""

from __future__ import annotations

import itertools
import math

from asterisk_logs.backend import CONTROL_PERIOD_NS
from asterisk_logs.gait.params import ALIGN_MAX_RAD, TRACK_TICKS, GaitParams
from asterisk_logs.gait.pathsearch import clear_of, search_path
from asterisk_logs.gait.state import Cycle, Move, Point
from asterisk_logs.gait.swing import (
    PASS_OVER_M,
    LadderEstimate,
    locate_ladder,
    sample_path,
    swing_waypoints,
)
from asterisk_logs.geometry import N_LEGS, RobotModel
from asterisk_logs.legmath import Flat, TickKinematics
from asterisk_logs.phases import LegRole

__all__ = ["Planner", "Point"]


class Planner:
    """Where the moving leg goes, read from the cycle's commands and the holding legs' hooks."""

    def __init__(
        self,
        gait: GaitParams,
        *,
        model: RobotModel,
        tk: TickKinematics,
        planar: bool,
        cycle: Cycle,
        move: Move,
    ) -> None:
        self.gait = gait
        self.model = model
        self.cycle = cycle
        self.move = move
        self.tk = tk
        #: J1 held at its command, the feet in the leg planes (the controller's j1_hold).
        self._planar = planar
        dt = CONTROL_PERIOD_NS * 1e-9
        self.swing_step = gait.swing_speed * dt
        self.approach_step = gait.approach_speed * dt

    def reached(self, leg: int, point: tuple[float, float] | None) -> tuple[float, float]:
        """The foot the leg reaches for ``point`` (the IK clamps it into the workspace)."""
        assert point is not None
        q, _ = self._leg_inverse(leg, point)
        foot = self.tk.leg_foot(leg, q)
        return foot[0], foot[2]

    def _leg_inverse(self, leg: int, point: tuple[float, float]) -> tuple[Flat, bool]:
        """The leg's angles (3) for its foot at ``point`` (x, z) at its command's y, and
        whether it reaches it."""
        target = [point[0], self.cycle.p_d[3 * leg + 1], point[1]]
        return self.tk.leg_inverse(leg, target, self.cycle.q_cmd[3 * leg], self._planar)

    def hook_point(
        self, leg: int, rung: tuple[float, float], s: float, only_reachable: bool = True
    ) -> tuple[float, float] | None:
        """The foot placing the rung ``s`` out of the hook along its opening, or None.

        The hook turns with the tibia as the foot moves, so the point is the fixed point of
        p = rung + s·s_d(p): the rung then slides straight along the U, never across it.
        None if that foot position is out of reach.
        """
        p = rung
        for _ in range(4):
            sx, sz = self.posture_support(leg, p)
            p = (rung[0] + s * sx, rung[1] + s * sz)
        return p if not only_reachable or self.reachable(leg, p) else None

    def farthest_hook_point(
        self, leg: int, rung: tuple[float, float], s: float, step: float
    ) -> tuple[Point, float] | None:
        """(point, s') of the farthest hook point the leg reaches ``s`` out from ``rung`` or
        nearer, ``step`` at a time down to ``min_clearance`` (the prongs' tips still clear the
        rung); None if none is in reach (a leg near its J1 cannot fold: the edge of its
        workspace)."""
        while (point := self.hook_point(leg, rung, s)) is None:
            s -= step
            if s < self.gait.min_clearance - 1e-9:
                return None
        return point, s

    def follow(self, leg: int) -> bool:
        """Move the leg's command one sample along its path; False when the path is done."""
        if not self.move.path:
            return False
        x, z = self.move.path.pop(0)
        self.cycle.p_d[3 * leg] = x
        self.cycle.p_d[3 * leg + 2] = z
        return True

    def ladder(self, feet: Flat, e: Flat, support: Flat, exclude: int) -> LadderEstimate:
        """The ladder located from the hooks of the legs in stance (relative rung indices).

        A loaded holding hook (E above ``release_error``) pins its rung across its U (weight 1,
        within ``hook_play``), an unloaded one less surely (0.1: it may have drifted off); a hook
        whose error presses the rung onto the base of its U (E above ``release_error``, along
        -s_d) pins it along the U too, ``hook_play`` out from the centre (1); otherwise weakly
        (0.01: the rung may sit anywhere in the U's channel). The roll's prior is the roll the
        six hooks showed when all last held (:attr:`Cycle.roll`): the hooks lie within 70 mm
        of the body's centre line, so with a side leg off its rung and the other side's lower
        hook unloaded the entries barely fix the roll, and the body rolls up to 11 deg in a
        cycle (350 mm); yaw and pitch stay centred on 0 (the pose law turns the yaw back on the
        estimate, and a prior that followed it would hold the turn it is to undo).
        """
        seated = []
        for leg in range(N_LEGS):
            if leg == exclude or self.cycle.role[leg] != LegRole.STANCE:
                continue
            i = 3 * leg
            ex, ez = e[i], e[i + 2]
            sx, sz = support[2 * leg], support[2 * leg + 1]
            err = math.hypot(ex, ez)
            on_base = err > self.gait.release_error and -(ex * sx + ez * sz) > 0.8 * err
            foot = (feet[i], feet[i + 1], feet[i + 2], self.cycle.rung[leg])
            play = self.gait.hook_play
            loaded = err > self.gait.release_error
            seated.append((*foot, -sz, sx, 0.0, 1.0 if loaded else 0.1))
            seated.append((*foot, sx, sz, play if on_base else -play, 1.0 if on_base else 0.01))
        return locate_ladder(seated, self.model.ladder.rung_spacing_m, (0.0, 0.0, self.cycle.roll))

    def align_j1(self, leg: int, feet: Flat, e: Flat, support: Flat) -> None:
        """Turn the moving leg's J1 so that its U runs along its rungs as the other hooks
        locate them (their roll in the body frame), at most ``ALIGN_MAX_RAD`` from where it
        was (``align_roll``; planar moves only): a U turned 12 deg against its rung binds."""
        if not self.gait.align_roll or not self._planar:
            return
        home = self.move.j1_home
        slope = self.ladder(feet, e, support, leg).z_y
        turn = self.tk.j1_along(leg, slope, home) - home
        self.cycle.j1_goal[leg] = home + max(-ALIGN_MAX_RAD, min(ALIGN_MAX_RAD, turn))

    def rungs_up(self, leg: int) -> int:
        """Rungs the moving leg goes up: 1 in a transfer, 0 when it hooks its rung again."""
        return 0 if self.cycle.reseat and self.cycle.reseat[0] == leg else 1

    def goal(self, leg: int) -> str:
        return "the next rung" if self.rungs_up(leg) else "its rung"

    def target(self, leg: int, feet: Flat, e: Flat, support: Flat) -> tuple[float, float]:
        """(x, z) of the hook centre seated on the rung the leg goes to, at the leg's y."""
        return self._target_on(self.ladder(feet, e, support, leg), leg, feet)

    def _target_on(self, ladder: LadderEstimate, leg: int, feet: Flat) -> Point:
        return ladder.at(self.cycle.rung[leg] + self.rungs_up(leg), feet[3 * leg + 1])

    def posture_support(self, leg: int, point: tuple[float, float]) -> tuple[float, float]:
        """Supporting direction (x, z) of the leg with its foot at ``point``."""
        q, _ = self._leg_inverse(leg, point)
        return self.tk.leg_support(leg, q)

    def reachable(self, leg: int, point: tuple[float, float], bend: float = 0.0) -> bool:
        """The leg reaches ``point`` (with its knee bent at least ``bend`` [rad])."""
        q, ok = self._leg_inverse(leg, point)
        return ok and abs(q[2]) >= bend

    def plan_swing(self, leg: int, feet: Flat, e: Flat, support: Flat) -> None:
        """The swing from the leg's command to its rung; a wait where the rung is out of
        reach (the holding legs bring the body to the height this leg works at meanwhile:
        HoldLaw.hold_height, pressing past r: ``reach_press``), the gait stopped where no path
        reaches it."""
        plan = self._swing_plan(leg, self.ladder(feet, e, support, leg), feet)
        if plan is None:
            if self.cycle.role[leg] != LegRole.SWING:
                self.cycle.role[leg] = LegRole.SWING
                self.move.sub_tick = 0
            self.move.path = []
            self.move.replan = True
            self.move.reach_wait = True
            if self.move.sub_tick > self.gait.timeout_ticks:
                self.cycle.fault(f"leg {leg}: {self.goal(leg)} stays out of reach")
            return
        self.move.replan = False
        if not plan[0]:
            self.cycle.fault(f"leg {leg}: no swing path to {self.goal(leg)} within reach")
            return
        self._adopt(leg, plan)

    def track_swing(self, leg: int, feet: Flat, e: Flat, support: Flat) -> None:
        """The rung a swinging leg goes to, located again every ``TRACK_TICKS`` samples
        (``swing_track``): moved farther than ``swing_track`` since the plan (the body turns
        as the other legs take the load: 8 deg of pitch while leg 1 swings at l = 345 mm
        moves its next rung 48 mm), the rest of the swing is planned again from the command;
        kept as it is where no new path reaches the rung."""
        if not self.gait.swing_track or self.move.sub_tick % TRACK_TICKS:
            return
        ladder = self.ladder(feet, e, support, leg)
        moved = math.dist(self._target_on(ladder, leg, feet), self.move.swing_target)
        if moved <= self.gait.swing_track:
            return
        plan = self._swing_plan(leg, ladder, feet)
        if plan is None or not plan[0]:
            return
        self.cycle.events.append(
            f"gait: leg {leg}'s rung moved {moved * 1e3:.0f} mm while it swung: plans again"
        )
        self._adopt(leg, plan)

    def _adopt(self, leg: int, plan: tuple[list[Point], float, Point]) -> None:
        pts, c, target = plan
        self.move.path = sample_path(pts, self.swing_step)[1:]
        self.move.s = c
        self.move.swing_target = target
        self.cycle.role[leg] = LegRole.SWING

    def _swing_plan(
        self, leg: int, ladder: LadderEstimate, feet: Flat
    ) -> tuple[list[Point], float, Point] | None:
        """(corner points, clearance, target) of a swing from the leg's command to its rung
        on ``ladder`` (the other hooks'); None if the rung is out of reach, no points if no
        path reaches it."""
        target = self._target_on(ladder, leg, feet)
        reach = self.farthest_hook_point(leg, target, self.gait.clearance, 0.003)
        if reach is None:
            return None
        ap, c = reach
        here = (self.cycle.p_d[3 * leg], self.cycle.p_d[3 * leg + 2])
        z_old, z_new = self.move.rung_point[1], target[1]
        rungs = (self.move.rung_point, target)
        if not self.rungs_up(leg):  # back onto its own rung: pass it half-way to the next one
            z_new = (
                z_old + (1.0 if self.cycle.upper[leg] else -1.0) * self.model.ladder.rung_spacing_m
            )
        # The natural sides, then in front, then behind; wide of the rungs if the leg reaches.
        # A path that crosses the rung plane does so half-way between the rungs, or else a
        # quarter of the way from the next rung or from the old one (near its J1 a leg cannot
        # fold enough to pass half-way: leg 3 at l = 340 mm).
        # The path comes in ``side_clearance`` / 2 farther out than the approach point, then
        # moves straight onto it along the U: the hook's prongs pass well clear of the rung.
        side_c = self.gait.side_clearance
        far = self.hook_point(leg, target, c + 0.5 * side_c)
        entry = [far, ap] if far is not None else [ap]
        search = bool(self.gait.path_search)
        k, y = self.cycle.rung[leg], feet[3 * leg + 1]
        # The rungs it passes: the one it leaves, and the ladder's around it.
        near = (
            [self.move.rung_point, *(ladder.at(k + j, y) for j in (-1, 0, 1, 2))] if search else []
        )
        clear = clear_of(here, ap, near, PASS_OVER_M)
        options = itertools.product((0.5, 0.75, 0.25), (1.25, 1.0, 0.8), (0.0, -1.0, 1.0))
        for f, wide, free in options:
            between = z_old + f * (z_new - z_old)
            pts = swing_waypoints(here, entry[0], rungs, between, wide * side_c, free)
            pts += entry[1:]
            if all(self.reachable(leg, p) and clear(p) for p in sample_path(pts, 0.01)):
                return pts, c, target
        if search:
            found = search_path(here, entry[0], lambda p: self.reachable(leg, p), near, PASS_OVER_M)
            if found is not None:
                pts = found + entry[1:]
                if all(self.reachable(leg, p) for p in sample_path(pts, 0.01)):
                    return pts, c, target
        return [], c, target

    def plan_approach(self, leg: int, feet: Flat, e: Flat, support: Flat) -> None:
        # The rung located again: the body has moved while the leg swung.
        self.move.rung_point = self.target(leg, feet, e, support)
        self.align_j1(leg, feet, e, support)
        sx, sz = self.posture_support(leg, self.move.rung_point)
        self.move.approach_dir = (sx, sz)
        self.move.aim = self.move.rung_point
        self.move.tries = 0
        self.move.shift = 1.0
        self.move.press = 0
        self.move.wiggle = 0
        self.move.retract = False
        self.cycle.rung[leg] += self.rungs_up(leg)
        self.cycle.role[leg] = LegRole.APPROACH
        self.move.sub_tick = 0
