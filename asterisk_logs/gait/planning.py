"""Where a moving leg goes: the ladder located from the other legs' hooks, reachable hook
points, and the swing and approach plans of :class:`asterisk_logs.gait.transfer.LegTransfer`.
The gait's state lives on the object (:class:`asterisk_logs.gait.climb.ClimbGait`)."""

from __future__ import annotations

import itertools
import math

from asterisk_logs.gait.params import _APPROACH, _STANCE, _SWING, GaitParams
from asterisk_logs.gait.swing import LadderEstimate, locate_ladder, sample_path, swing_waypoints
from asterisk_logs.geometry import N_LEGS, RobotModel
from asterisk_logs.legmath import Flat, TickKinematics

__all__ = ["Point", "TransferPlanning"]

Point = tuple[float, float]


class TransferPlanning:
    """The gait's state and its planning helpers; :class:`LegTransfer` derives from it."""

    gait: GaitParams
    model: RobotModel
    events: list[str]
    stop_reason: str | None
    _tk: TickKinematics
    _upper: list[bool]
    _phase: int
    _p_d: Flat
    _q_cmd: Flat
    _role: list[int]
    _rung: list[int]
    _pair_at: int
    _reseat: list[int]
    _seating: dict[int, list[float]]
    _slack: list[float]
    _path: list[Point]
    _sub_tick: int
    _quiet: int
    _approach_dir: Point
    _baseline: float
    _baseline_across: float
    _trim: float
    _unhook_try: int
    _backing: bool
    _replan: bool
    _exit_base: Point
    _s0: float
    _press: int
    _press_across: float
    _press_s: float
    _squeezers: set[int]
    _rung_point: Point
    _aim: Point
    _s: float
    _tries: int
    _strikes: int
    _catch_side: float
    _catch_base: float
    _shift: float
    _retract: bool
    _swing_step: float
    _approach_step: float
    _planar: bool

    def _fault(self, text: str) -> None:
        self.stop_reason = f"gait fault: {text}"
        self.events.append(self.stop_reason)
        self._role = [_STANCE] * N_LEGS  # everything holds where it is
        self._reseat.clear()
        self._seating.clear()

    def _set_foot(self, leg: int, point: tuple[float, float]) -> None:
        self._p_d[3 * leg] = point[0]
        self._p_d[3 * leg + 2] = point[1]

    def _reached(self, leg: int, point: tuple[float, float] | None) -> tuple[float, float]:
        """The foot the leg reaches for ``point`` (the IK clamps it into the workspace)."""
        assert point is not None
        targets = list(self._p_d)
        targets[3 * leg] = point[0]
        targets[3 * leg + 2] = point[1]
        q, _ = self._tk.inverse(targets, self._q_cmd[0::3], self._planar)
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

    def _rungs_up(self, leg: int) -> int:
        """Rungs the moving leg goes up: 1 in a transfer, 0 when it hooks its rung again."""
        return 0 if self._reseat and self._reseat[0] == leg else 1

    def _goal(self, leg: int) -> str:
        return "the next rung" if self._rungs_up(leg) else "its rung"

    def _target(self, leg: int, feet: Flat, e: Flat, support: Flat) -> tuple[float, float]:
        """(x, z) of the hook centre seated on the rung the leg goes to, at the leg's y."""
        rung = self._rung[leg] + self._rungs_up(leg)
        return self._ladder(feet, e, support, leg).at(rung, feet[3 * leg + 1])

    def _posture_support(self, leg: int, point: tuple[float, float]) -> tuple[float, float]:
        """Supporting direction (x, z) of the leg with its foot at ``point``."""
        targets = list(self._p_d)
        targets[3 * leg] = point[0]
        targets[3 * leg + 2] = point[1]
        q, _ = self._tk.inverse(targets, self._q_cmd[0::3], self._planar)
        _, support = self._tk.forward(q)
        return support[2 * leg], support[2 * leg + 1]

    def _reachable(self, leg: int, point: tuple[float, float], bend: float = 0.0) -> bool:
        """The leg reaches ``point`` (with its knee bent at least ``bend`` [rad])."""
        targets = list(self._p_d)
        targets[3 * leg] = point[0]
        targets[3 * leg + 2] = point[1]
        q, ok = self._tk.inverse(targets, self._q_cmd[0::3], self._planar)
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
                self._fault(f"leg {leg}: {self._goal(leg)} stays out of reach")
            return
        self._replan = False
        here = (self._p_d[3 * leg], self._p_d[3 * leg + 2])
        z_old, z_new = self._rung_point[1], target[1]
        rungs = (self._rung_point, target)
        if not self._rungs_up(leg):  # back onto its own rung: pass it half-way to the next one
            z_new = z_old + (1.0 if self._upper[leg] else -1.0) * self.model.ladder.rung_spacing_m
        # The natural sides, then in front, then behind; wide of the rungs if the leg reaches.
        # A path that crosses the rung plane does so half-way between the rungs, or else a
        # quarter of the way from the next rung or from the old one (near its J1 a leg cannot
        # fold enough to pass half-way: leg 3 at l = 340 mm).
        # The path comes in ``side_clearance`` / 2 farther out than the approach point, then
        # moves straight onto it along the U: the hook's prongs pass well clear of the rung.
        side_c = self.gait.side_clearance
        far = self._hook_point(leg, target, c + 0.5 * side_c)
        entry = [far, ap] if far is not None else [ap]
        options = itertools.product((0.5, 0.75, 0.25), (1.25, 1.0, 0.8), (0.0, -1.0, 1.0))
        for f, clear, free in options:
            between = z_old + f * (z_new - z_old)
            pts = swing_waypoints(here, entry[0], rungs, between, clear * side_c, free)
            pts += entry[1:]
            if all(self._reachable(leg, p) for p in sample_path(pts, 0.01)):
                break
        else:
            self._fault(f"leg {leg}: no swing path to {self._goal(leg)} within reach")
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
        self._rung[leg] += self._rungs_up(leg)
        self._role[leg] = _APPROACH
        self._sub_tick = 0
