"""A moving leg's approach onto its rung (paper III-B, phase 2-4's last step): the guarded
move against the target's supporting direction, the press and the proof across the U that
tell a seat from a prong, and the retries aside (docs/gait.md#moving-a-leg). Started by
:class:`asterisk_logs.gait.transfer.LegTransfer` once the swing has brought the hook to its
approach point; it moves the gait's :class:`~asterisk_logs.gait.state.Cycle` and
:class:`~asterisk_logs.gait.state.Move`."""

from __future__ import annotations

from asterisk_logs.gait.params import PRESS_TICKS, SETTLE_TICKS, max_tries
from asterisk_logs.gait.planning import Planner
from asterisk_logs.gait.state import Point
from asterisk_logs.gait.swing import sample_path
from asterisk_logs.legmath import Flat
from asterisk_logs.phases import LegRole

__all__ = ["Approach"]


class Approach:
    """The approach of the moving leg (module docstring), planning with ``plan``."""

    def __init__(self, plan: Planner) -> None:
        self.plan = plan
        self.gait = plan.gait
        self.cycle = plan.cycle
        self.move = plan.move
        self._tk = plan.tk
        self.approach_step = plan.approach_step

    def tick(self, leg: int, e: Flat) -> None:
        """Guarded move onto the rung; a prong striking it, or no contact, is retried aside.

        Seated: the error against the approach rises by ``seat_error`` within ``seat_depth`` of
        the rung estimate (the U's base met the rung), holds while pressing on, and holds while
        the command moves across the U to either side (:meth:`_wiggle_tick`; a rung beside a
        prong or jammed in the mouth lets it go on one side). A rung met off-centre slides along a
        prong's rounded tip into the U's mouth while the leg pushes on (the servo's compliance
        lets the hook move aside). A tip that stands on the rung (the error against the
        approach reaches ``caught_error``) ends the try, and so does a try that meets nothing:
        the hook backs off and aims again ``search_step`` aside, alternately on either side of
        the estimate and farther each time (0, +1, -1, +2, ... steps), the first way being
        the one the first strike pushed the foot towards.
        """
        g = self.gait
        i = 3 * leg
        ax, az = self.move.approach_dir
        tx, tz = -az, ax  # across the approach, in the leg plane
        if self.move.path:  # moving to the next try's start
            self.plan.follow(leg)
            self.move.sub_tick = 0
            return
        feet_x, feet_z = (
            self.cycle.p_d[i] - e[i],
            self.cycle.p_d[i + 2] - e[i + 2],
        )  # the measured foot
        against = -(e[i] * ax + e[i + 2] * az)  # the rung holds the hook back along -s_t
        across = e[i] * tx + e[i + 2] * tz
        if self.move.sub_tick <= SETTLE_TICKS:  # the move's lag dies out, then the baselines
            self.move.baseline = against
            self.move.baseline_across = across
            return
        if self.move.retract:
            self._retract_tick(leg, (tx, tz))
            return
        pressed = against - self.move.baseline
        if self.move.wiggle and self._wiggle_tick(leg, pressed, (against, (feet_x, feet_z))):
            return
        if pressed > g.caught_error and not self.move.press:  # a prong's tip stands on the rung
            if not self.move.tries:  # the tip pushed the foot across, towards the rung's side
                self.move.shift = -1.0 if across >= self.move.baseline_across else 1.0
            self._retry(leg, f"struck the rung with a prong {self.move.s * 1e3:.0f} mm out")
            return
        if self._press_tick(leg, pressed, (against, across), (feet_x, feet_z), e):
            return
        s_next = self.move.s - self.approach_step
        point = self.plan.hook_point(leg, self.move.aim, s_next)
        if point is None and s_next >= g.min_clearance:  # the workspace's edge: on to where
            point = self._try_start(leg, s_next - self.approach_step)  # it reaches
            if point is not None:
                here = (self.cycle.p_d[i], self.cycle.p_d[i + 2])
                self.move.path = sample_path([here, point], self.approach_step)[1:]
                return
        if s_next < -g.overshoot or point is None:
            self._retry(leg, "found no rung")
            return
        self.move.s = s_next
        self.cycle.set_foot(leg, point)
        self.move.approach_dir = self.plan.posture_support(leg, point)

    def _press_tick(self, leg: int, pressed: float, error: Point, foot: Point, e: Flat) -> bool:
        """The press that proves a contact, then the proof across the U (or the seat itself);
        True when it took the sample. ``error``: (against, across) the approach [m]; ``foot``:
        the leg's measured foot; ``e``: every leg's error.

        With ``press_ladder`` the press and the slide are read against the holding hooks
        (:meth:`Cycle.holders_foot`, at the first contact and at the press's end): a leg that
        pushes its rung moves the body too (leg 3 pushes it off the ladder from the centre
        rung, so its error rises less than its command travels), and the holding feet show
        that motion.
        """
        g = self.gait
        i = 3 * leg
        against, across = error
        # Contact near the rung estimate is the U's base; farther out the rung is still
        # sliding along a prong's rounded tip into the mouth: go on pushing. A contact is
        # proven by pressing on: the base holds firm, the outside of a prong slides off.
        if self.move.press == 0 and pressed > g.seat_error and self.move.s <= g.seat_depth:
            self.move.press = 1
            self.move.press_across = across
            self.move.press_s = self.move.s
            self.move.press_holders = self.cycle.holders_foot(e, leg)
        elif self.move.press:
            self.move.press += 1
        if self.move.press <= PRESS_TICKS:
            return False
        slid, firm = across - self.move.press_across, pressed
        if g.press_ladder:  # the body's own motion since the contact is not the hook's
            holders = self.cycle.holders_foot(e, leg)
            hx = holders[0] - self.move.press_holders[0]
            hz = holders[1] - self.move.press_holders[1]
            ax, az = self.move.approach_dir
            firm -= hx * ax + hz * az
            slid += hx * -az + hz * ax
        self.move.press = 0
        if abs(slid) > 2.0 * g.hook_play or firm < g.seat_error + 0.001:
            self._retry(leg, f"met something that gave way ({slid * 1e3:+.1f} mm across)")
        elif g.seat_wiggle > 0:  # prove it across the U first
            self.move.wiggle = 1
            self.move.wiggle_at = 0.0
            self.move.held = [pressed, pressed]
            self.move.wiggle_centre = (self.cycle.p_d[i], self.cycle.p_d[i + 2])
        else:
            self._seated(leg, against, foot)
        return True

    def _seated(self, leg: int, against: float, foot: Point) -> None:
        """The hook holds its rung: the leg is in stance."""
        g = self.gait
        i = 3 * leg
        held = ""
        if g.seat_wiggle > 0:
            held = ", held {:.1f}/{:.1f} mm across".format(*(1e3 * f for f in self.move.held))
        self.cycle.events.append(
            f"gait: leg {leg} seated on rung {self.cycle.rung[leg]:+d} "
            f"(try {self.move.tries + 1}, error {against * 1e3:.1f} mm, "
            f"{-self.move.press_s * 1e3:+.1f} mm past the estimate{held})"
        )
        self.cycle.role[leg] = LegRole.STANCE
        self.move.press = 0
        self.move.wiggle = 0
        if leg in self.cycle.j1_goal:  # back into its plane of before, holding its rung
            self.cycle.j1_goal[leg] = self.move.j1_home
        # It holds the goals of its last command (pressed onto the rung); a hook put back
        # on its own rung rests where it is, as it was (not pressing: no internal force).
        self.cycle.p_d[i : i + 3] = self._tk.foot(leg, self.cycle.q_cmd)
        self.cycle.slack[leg] = 0.0
        if self.cycle.reseat and self.cycle.reseat[0] == leg:
            self.cycle.reseat.pop(0)
            self.cycle.p_d[i], self.cycle.p_d[i + 2] = foot
        else:
            self.cycle.pair_at += 1

    def _wiggle_tick(self, leg: int, pressed: float, seat: tuple[float, Point]) -> bool:
        """One sample of a seat's proof across the U; True when it took the sample.

        The command moves across the U (in the leg plane) at the approach speed,
        ``seat_wiggle`` to one side and back, then to the other side and back, while the
        error against the approach (``pressed``, above the try's start) is watched. A rung in
        the U's channel holds the base wherever the hook goes within its play: the press stays.
        A rung beside a prong, or not yet at the base (jammed in the mouth), lets the hook go
        on along the approach on at least one side: the press is lost (below ``seat_hold``),
        and the approach pushes on from where it is (its next contact is proven again; none
        ends the try). Back at the centre, a press above ``caught_error`` is a prong's tip on
        the rung (a retry) if the contact began short of the rung estimate; else the leg is
        seated (``seat``: the error against, the foot). A tip meets the rung 15 mm (the prongs'
        reach) before the base would: a tip met past the estimate would put the rung 15 mm or
        more beyond it, where the estimate's base is the reading it supports, and a base
        pressed on for the proof's samples reaches that error too (6-10 mm; a tip's refusal
        at 8.1 mm of a rung in the U, at the U's base, truth, sent the search aside of it).
        """
        g = self.gait
        mv = self.move
        way = 1.0 if mv.wiggle <= 2 else -1.0
        if mv.wiggle in {1, 3}:  # out to one side
            side = 0 if way > 0 else 1
            mv.held[side] = min(mv.held[side], pressed)
            if abs(mv.wiggle_at) >= g.seat_wiggle - 1e-9:
                mv.wiggle += 1
            else:
                mv.wiggle_at += way * min(self.approach_step, g.seat_wiggle - abs(mv.wiggle_at))
        elif way * mv.wiggle_at > 0:  # back to the centre
            mv.wiggle_at -= way * min(self.approach_step, abs(mv.wiggle_at))
        else:
            mv.wiggle = 3 if mv.wiggle == 2 else -1
        cx, cz = mv.wiggle_centre
        ax, az = mv.approach_dir
        self.cycle.set_foot(leg, (cx - mv.wiggle_at * az, cz + mv.wiggle_at * ax))
        if mv.wiggle != -1:
            return True
        mv.wiggle = 0
        if min(mv.held) < g.seat_hold:
            self.cycle.events.append(
                "gait: leg {} lost its press across the U ({:.1f}/{:.1f} mm): pushes on".format(
                    leg, *(1e3 * h for h in mv.held)
                )
            )
            return False
        if pressed > g.caught_error and mv.press_s > 0.0:
            self._retry(leg, f"stands a prong on the rung (error {pressed * 1e3:.1f} mm)")
        else:
            self._seated(leg, *seat)
        return True

    def _retract_tick(self, leg: int, across: Point) -> None:
        """Back off the rung, then start the next try ``search_step`` aside (or stop)."""
        g = self.gait
        i = 3 * leg
        tx, tz = across
        s_next = self.move.s + self.approach_step
        point = self.plan.hook_point(leg, self.move.aim, s_next)
        if s_next < g.clearance and point is not None:
            self.move.s = s_next
            self.cycle.set_foot(leg, point)
            return
        self.move.retract = False
        start = None
        while start is None and self.move.tries + 1 < max_tries(g):
            self.move.tries += 1
            k = (self.move.tries + 1) // 2 * (1 if self.move.tries % 2 else -1)  # +1 -1 +2 ...
            off = k * g.search_step * self.move.shift
            self.move.aim = (self.move.rung_point[0] + off * tx, self.move.rung_point[1] + off * tz)
            start = self._try_start(leg, self.move.s)  # None: out of reach
        if start is None:
            self.cycle.fault(f"leg {leg} found no rung within reach")
            return
        here = (self.cycle.p_d[i], self.cycle.p_d[i + 2])
        self.move.path = sample_path([here, start], self.approach_step)[1:]

    def _try_start(self, leg: int, s: float) -> Point | None:
        """The farthest hook point from the aim, ``s`` out or nearer, that the leg reaches
        (:meth:`Planner.farthest_hook_point`), ``move.s`` set to it; None if none."""
        reach = self.plan.farthest_hook_point(leg, self.move.aim, s, self.approach_step)
        if reach is None:
            return None
        self.move.s = reach[1]
        return reach[0]

    def _retry(self, leg: int, what: str) -> None:
        if self.move.tries + 1 >= max_tries(self.gait):
            self.cycle.fault(f"leg {leg} {what} on every try")
            return
        self.cycle.events.append(f"gait: leg {leg} {what}: backs off and tries aside")
        self.move.retract = True
