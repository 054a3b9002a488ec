"""Moving one leg to its next rung (paper III-B phases 2-4): the roles unload, unhook,
swing and approach of :class:`asterisk_logs.gait.climb.ClimbGait`, one sample at a time.
Where the leg goes (the ladder, the swing path) is planned in :mod:`asterisk_logs.gait.planning`.
The gait's state lives on the object; these are its per-leg steps."""

from __future__ import annotations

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
    _SWING_REPLANS,
    _UNHOOK,
    _UNHOOK_SHIFTS,
    _UNLOAD,
    PAIRS,
    max_tries,
)
from asterisk_logs.gait.planning import Point, TransferPlanning
from asterisk_logs.gait.swing import sample_path
from asterisk_logs.legmath import Flat

__all__ = ["LegTransfer"]


class LegTransfer(TransferPlanning):
    """The per-leg part of the gait (module docstring); :class:`ClimbGait` derives from it."""

    def _enter(self, phase: int) -> None:
        raise NotImplementedError

    def _transfer_tick(self, feet: Flat, support: Flat, e: Flat) -> None:
        pair = PAIRS[self._phase - 1]
        if self._pair_at >= len(pair):
            self._enter(_LIFT if self._phase == 3 else self._phase + 1)
            return
        self._move_leg(pair[self._pair_at], feet, support, e)

    def _move_leg(self, leg: int, feet: Flat, support: Flat, e: Flat) -> None:
        """One sample of the leg's move (to its next rung, or back onto its own: _reseat)."""
        role = self._role[leg]
        g = self.gait
        i = 3 * leg
        err = math.sqrt(e[i] ** 2 + e[i + 2] ** 2)
        self._sub_tick += 1
        if role == _STANCE:
            self._squeezers.discard(leg)
            self._role[leg] = _UNLOAD
            self._sub_tick = 0
            self._quiet = 0
            self._strikes = 0
            self._catch_side = 1.0
            self._catch_base = 0.0
        elif role == _UNLOAD:
            self._unload_tick(leg, feet, err)
        elif role == _UNHOOK:
            self._unhook_tick(leg, feet, e, support, err)
        elif role == _SWING:
            if self._replan:
                self._plan_swing(leg, feet, e, support)
            elif err > g.caught_error:
                self._struck(leg, feet, e, support, err)
            elif not self._follow(leg):
                self._plan_approach(leg, feet, e, support)
        elif role == _APPROACH:
            self._approach_tick(leg, e)

    def _struck(self, leg: int, feet: Flat, e: Flat, support: Flat, err: float) -> None:
        """A swinging hook met something (the body moved since the plan): it stops where its
        foot is, the rungs are located again, and the swing is planned anew from there."""
        what = f"leg {leg} struck something while swinging (E {err * 1e3:.1f} mm)"
        if self._strikes >= _SWING_REPLANS:
            self._fault(what)
            return
        self._strikes += 1
        self._sub_tick = 0  # the replan's wait for a reachable rung starts now
        self.events.append(f"gait: {what}: stops and plans again from there")
        i = 3 * leg
        self._set_foot(leg, (feet[i], feet[i + 2]))
        ladder = self._ladder(feet, e, support, leg)
        self._rung_point = ladder.at(self._rung[leg], feet[i + 1])
        self._path = []
        self._replan = True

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
        reaches ``caught_error`` is held by a prong's tip: it moves back in and leaves again
        with the U shifted across by 1, then 2 ``hook_play`` towards the side its error across
        the U pointed to at the first catch (where the rung holds it), then by 1 and 2 to the
        other side (:data:`~asterisk_logs.gait.params._UNHOOK_SHIFTS`).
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
            if self._unhook_try + 1 >= len(_UNHOOK_SHIFTS):
                self._fault(f"leg {leg} caught on its rung while unhooking, on every try")
            else:
                if self._unhook_try == 0:
                    # The rung holds the hook back from the side it lies on: the error across
                    # the U points to it, and the next try leaves with the U shifted that way.
                    across = e[i] * -sz + e[i + 2] * sx - self._catch_base
                    self._catch_side = 1.0 if across >= 0 else -1.0
                side = "the other side" if _UNHOOK_SHIFTS[self._unhook_try + 1] < 0 else "aside"
                self.events.append(f"gait: leg {leg} caught on its rung: backs in, tries {side}")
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
            # The error across the U while the hook rests (the leg's own sag): a catch is
            # read against it.
            self._catch_base = e[i] * -sz + e[i + 2] * sx
            est = self._ladder(feet, e, support, leg).at(self._rung[leg], feet[i + 1])
            along = (est[0] - feet[i]) * sx + (est[1] - feet[i + 2]) * sz
            along = min(max(along, -_CHANNEL_M), g.hook_play)  # inside the U
            self._exit_base = (feet[i] + along * sx, feet[i + 2] + along * sz)
            self._s0 = -along  # the exit starts where the hook is
        off = _UNHOOK_SHIFTS[self._unhook_try] * g.hook_play * self._catch_side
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
        feet_x, feet_z = self._p_d[i] - e[i], self._p_d[i + 2] - e[i + 2]  # the measured foot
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
            self._press_s = self._s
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
                f"(try {self._tries + 1}, error {against * 1e3:.1f} mm, "
                f"{-self._press_s * 1e3:+.1f} mm past the estimate)"
            )
            self._role[leg] = _STANCE
            self._press = 0
            # It holds the goals of its last command (pressed onto the rung); a hook put back
            # on its own rung rests where it is, as it was (not pressing: no internal force).
            self._p_d[i : i + 3] = self._tk.foot(leg, self._q_cmd)
            self._slack[leg] = 0.0
            if self._reseat and self._reseat[0] == leg:
                self._reseat.pop(0)
                self._p_d[i], self._p_d[i + 2] = feet_x, feet_z
            else:
                self._pair_at += 1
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
