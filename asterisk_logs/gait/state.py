"""What the climbing gait remembers between samples: the cycle (:class:`Cycle`: the phase, each
leg's role and rung, the commands) and the move of the one leg in transfer (:class:`Move`).

:class:`asterisk_logs.gait.climb.ClimbGait` owns one of each and hands them to its planner
(:mod:`asterisk_logs.gait.planning`), its leg mover (:mod:`asterisk_logs.gait.transfer`, with
its :mod:`asterisk_logs.gait.approach`) and its hold law (:mod:`asterisk_logs.gait.holding`);
``reset`` starts both afresh. Units: m, samples; points are (x, z) in the body frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from asterisk_logs.geometry import N_LEGS, UPPER_LEGS
from asterisk_logs.legmath import Flat
from asterisk_logs.phases import GaitPhase, LegRole

__all__ = ["Cycle", "Move", "Point"]

#: (x, z) [m] in a leg's plane, body frame.
Point = tuple[float, float]


def _upper() -> list[bool]:
    return [leg in UPPER_LEGS for leg in range(N_LEGS)]


def _start_rungs() -> list[int]:
    return [0 if leg in UPPER_LEGS else -1 for leg in range(N_LEGS)]


@dataclass(slots=True)
class Cycle:
    """The gait's cycle: phase and counters, per-leg roles and rungs, the commands."""

    #: The phase (paper III-B); the climb starts with the lift (IV-D's posture).
    phase: GaitPhase = GaitPhase.LIFT
    #: Samples in this phase (-1 on entering: the record counts the entering sample as 0).
    phase_tick: int = -1
    #: Samples of the wrapped controller in this lift.
    lift_tick: int = 0
    #: Samples since reset (the state record's tick).
    tick: int = 0
    #: Lifts completed (rungs climbed).
    climbed: int = 0
    #: Commanded feet, 18 values (x, y, z per leg) [m].
    p_d: Flat = field(default_factory=list)
    #: Commanded joint angles, 18 values [rad].
    q_cmd: Flat = field(default_factory=list)
    #: Per leg, what it does.
    role: list[LegRole] = field(default_factory=lambda: [LegRole.STANCE] * N_LEGS)
    #: Per leg, its rung relative to the cycle's top rung (upper legs 0, lower -1 at the start).
    rung: list[int] = field(default_factory=_start_rungs)
    #: Per leg, whether it is an upper leg (5, 0, 1).
    upper: list[bool] = field(default_factory=_upper)
    #: Legs of the current pair already moved.
    pair_at: int = 0
    #: Phase 1: hooks pressing onto their U's base: leg -> [s_dx, s_dz, base error, moved,
    #: samples the press has stood still to prove a contact].
    seating: dict[int, list[float]] = field(default_factory=dict)
    #: Phase 1: legs to hook onto their own rung again, in order.
    reseat: list[int] = field(default_factory=list)
    #: Per leg, how far the hold law moved it while it carried no load [m].
    slack: list[float] = field(default_factory=lambda: [0.0] * N_LEGS)
    #: Legs whose J1 turns (``align_roll``): leg -> the J1 command it goes to [rad]; while
    #: listed, the leg's command is kept in its turned plane.
    j1_goal: dict[int, float] = field(default_factory=dict)
    #: The body's roll against the ladder (the estimate's z_y [1]) as the six hooks showed it
    #: when all last held (each such sample's fit, its prior centred on the roll noted before):
    #: the centre of the estimate's roll prior.
    roll: float = 0.0
    #: Holding legs that let their internal load go (phase 1).
    squeezers: set[int] = field(default_factory=set)
    #: Holding legs whose command gave way to a servo near stall in this phase (``servo_spare``).
    spared: set[int] = field(default_factory=set)
    #: Gait events since the last drain (``/events``).
    events: list[str] = field(default_factory=list)
    #: Why the gait stopped ("done", "gait fault: ..."), or None.
    stop_reason: str | None = None

    def enter(self, phase: GaitPhase) -> None:
        """Start ``phase`` (its counters from zero) and say so."""
        self.phase = phase
        self.lift_tick = 0
        self.phase_tick = -1
        self.pair_at = 0
        self.spared.clear()
        self.events.append(f"gait: phase {phase.name.lower()} (cycle {self.climbed + 1})")

    def note_spared(self, legs: list[int]) -> None:
        """Say, once a phase, which holding legs gave way to a servo near stall."""
        for leg in legs:
            if leg not in self.spared:
                self.spared.add(leg)
                self.events.append(
                    f"gait: leg {leg} holds a servo near stall: its command gives way"
                )

    def fault(self, text: str) -> None:
        """Stop the gait: every leg holds where it is."""
        self.stop_reason = f"gait fault: {text}"
        self.events.append(self.stop_reason)
        self.role = [LegRole.STANCE] * N_LEGS
        self.reseat.clear()
        self.seating.clear()
        self.j1_goal.clear()

    def holders_foot(self, e: Flat, exclude: int) -> Point:
        """Mean measured foot (x, z) [m] of the legs in stance but ``exclude``: their hooks
        stay on their rungs, so it moves against the body's motion."""
        legs = [k for k in range(N_LEGS) if k != exclude and self.role[k] == LegRole.STANCE]
        n = max(len(legs), 1)
        x = math.fsum(self.p_d[3 * k] - e[3 * k] for k in legs) / n
        z = math.fsum(self.p_d[3 * k + 2] - e[3 * k + 2] for k in legs) / n
        return x, z

    def set_foot(self, leg: int, point: Point) -> None:
        """Command the leg's foot to ``point`` in its plane."""
        self.p_d[3 * leg] = point[0]
        self.p_d[3 * leg + 2] = point[1]


@dataclass(slots=True)
class Move:
    """The move of the leg in transfer (unload, unhook, swing, approach: docs/gait.md)."""

    #: Samples in the current role (or try).
    sub_tick: int = 0
    #: Consecutive samples with the error below ``release_error`` (unload).
    quiet: int = 0
    #: The J1 command the leg had before its move, restored once it is seated [rad].
    j1_home: float = 0.0
    #: Points still to command, one per sample (swing, moves between tries).
    path: list[Point] = field(default_factory=list)
    #: The swing must be planned (again) from where the foot is.
    replan: bool = False
    #: The swing waited for its rung to come into reach (``reach_press``).
    reach_wait: bool = False
    #: Swinging strikes so far.
    strikes: int = 0
    #: Swing: the rung (x, z) located when the path was planned.
    swing_target: Point = (0.0, 0.0)
    #: How far the rung lies out of the hook along its opening [m] (exit and approach).
    s: float = 0.0
    #: Unhook: the exit's start along the U [m], its base point, the try, backing in.
    s0: float = 0.0
    exit_base: Point = (0.0, 0.0)
    unhook_try: int = 0
    backing: bool = False
    #: Unhook: the commands this try's exit has left behind (backing in retraces them).
    trail: list[Point] = field(default_factory=list)
    #: Unhook: the command's correction across the U [m] (integral action).
    trim: float = 0.0
    #: Unhook: the error across the U while resting [m], and the side a catch showed (+-1).
    catch_base: float = 0.0
    catch_side: float = 1.0
    #: The rung (x, z) the leg leaves or goes to, and the point the current try aims at.
    rung_point: Point = (0.0, 0.0)
    aim: Point = (0.0, 0.0)
    #: Approach: the direction (s_d of the target posture), the errors at its start [m].
    approach_dir: Point = (0.0, 0.0)
    baseline: float = 0.0
    baseline_across: float = 0.0
    #: Approach: samples pressed on since the first contact, the error across and the
    #: distance out then [m].
    press: int = 0
    press_across: float = 0.0
    press_s: float = 0.0
    #: Approach: the holding legs' mean measured foot (x, z) at the first contact [m].
    press_holders: Point = (0.0, 0.0)
    #: Approach: tries so far, the first way to search aside (+-1), backing off.
    tries: int = 0
    shift: float = 1.0
    retract: bool = False
    #: Approach, proving a seat across the U (``seat_wiggle``): the stage (0: none; 1, 3: out
    #: to one side, then the other; 2, 4: back; -1: done), the command's offset across and
    #: the command at the centre [m], the least press (error against the approach) on each
    #: side [m].
    wiggle: int = 0
    wiggle_at: float = 0.0
    wiggle_centre: Point = (0.0, 0.0)
    held: list[float] = field(default_factory=lambda: [0.0, 0.0])
