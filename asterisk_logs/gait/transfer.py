"""Moving one leg to its next rung (paper III-B phases 2-4): the roles unload, unhook,
swing and approach of :class:`asterisk_logs.gait.climb.ClimbGait`, and the ladder located from
the other legs' hooks. The gait's state lives on the object; these are its per-leg steps."""

from __future__ import annotations

import itertools
import math

from asterisk_logs.gait.params import (
    _APPROACH,
    _CHANNEL_M,
    _LIFT,
    _MIN_BEND_RAD,
    _PRESS_TICKS,
    _RISE_TICKS,
    _SETTLE_TICKS,
    _STANCE,
    _SWING,
    _UNHOOK,
    _UNHOOK_TRIES,
    _UNLOAD,
    PAIRS,
    GaitParams,
    max_tries,
)
from asterisk_logs.gait.swing import LadderEstimate, locate_ladder, sample_path, swing_waypoints
from asterisk_logs.geometry import N_LEGS, RobotModel
from asterisk_logs.legmath import Flat, TickKinematics

__all__ = ["LegTransfer"]

Point = tuple[float, float]


class LegTransfer:
    """The per-leg part of the gait (module docstring); :class:`ClimbGait` derives from it."""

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
    _rung_point: Point
    _aim: Point
    _s: float
    _tries: int
    _shift: float
    _retract: bool
    _swing_step: float
    _approach_step: float

    def _enter(self, phase: int) -> None:
        raise NotImplementedError

    def _fault(self, text: str) -> None:
        self.stop_reason = f"gait fault: {text}"
        self.events.append(self.stop_reason)
        self._role = [_STANCE] * N_LEGS  # everything holds where it is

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
            self._unload_tick(leg, feet, err)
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

    def _unload_tick(self, leg: int, feet: Flat, err: float) -> None:
        """The command follows the measured foot until the servo's error (its load) is gone."""
        g = self.gait
        i = 3 * leg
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
            self._unhook_start(leg, feet, e, support)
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
            point, s_next = self._edge_exit(leg, (sx, sz), bend)
        if point is not None and s_next > self._s:
            self._s = s_next
            self._set_foot(leg, point)
        elif self._s >= g.min_clearance:
            self._plan_swing(leg, feet, e, support)
        else:
            self._fault(f"leg {leg} cannot leave its rung: no exit within reach")

    def _unhook_start(self, leg: int, feet: Flat, e: Flat, support: Flat) -> None:
        """Where the rung is in the U at the start of this try (the first: from the ladder)."""
        g = self.gait
        i = 3 * leg
        sx, sz = support[2 * leg], support[2 * leg + 1]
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

    def _edge_exit(self, leg: int, axis: Point, bend: float) -> tuple[Point | None, float]:
        """At the edge of the workspace (a stretched leg): one step out of the U at up to
        40 deg off its ``axis``, the turn nearest the axis the leg reaches; (None, s) if none."""
        i = 3 * leg
        sx, sz = axis
        here = (self._p_d[i], self._p_d[i + 2])
        step = self._approach_step
        for turn in (0.35, -0.35, 0.7, -0.7):
            c, sn = math.cos(turn), math.sin(turn)
            cand = (here[0] + step * (c * sx - sn * sz), here[1] + step * (sn * sx + c * sz))
            if self._reachable(leg, cand, bend):
                return cand, self._s + step * c
        return None, self._s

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
            self._retract_tick(leg, (tx, tz))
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

    def _retract_tick(self, leg: int, across: Point) -> None:
        """Back off the rung, then start the next try ``search_step`` aside (or stop)."""
        g = self.gait
        i = 3 * leg
        tx, tz = across
        s_next = self._s + self._approach_step
        point = self._hook_point(leg, self._aim, s_next)
        if s_next < g.clearance and point is not None:
            self._s = s_next
            self._set_foot(leg, point)
            return
        self._retract = False
        start = None
        while start is None and self._tries + 1 < max_tries(g):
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

    def _retry(self, leg: int, what: str) -> None:
        if self._tries + 1 >= max_tries(self.gait):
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
