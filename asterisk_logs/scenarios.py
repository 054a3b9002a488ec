"""Experiment scenarios: the body motion d_move per control tick, shared by every backend.

* ``hold``: hang on two rungs and balance, d_move = 0.
* ``paper-lift``: paper IV-D. Start hooked in the posture before gait phase 5; 200 samples with
  d_move = 0, then d_move = -1 mm per sample until the body has risen one rung spacing. The
  previous method's reference moves at 0.067 m/s instead (IV-E.2), -1.18 mm per 17.6 ms sample.
  A settling tail of d_move = 0 follows, so the end state is not caught mid-motion.
* ``climb``: the gait of paper III-B (:mod:`asterisk_logs.gait`) from the same start: the lift,
  then (hold, left, mid and right pairs to the next rungs, lift) until ``rungs`` lifts are done.
  The gait moves the body itself, so the schedule is only a budget of ticks; the run ends when
  the gait is done (or stops on a fault).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from asterisk_logs.backend import CONTROL_PERIOD_NS
from asterisk_logs.controllers.base import Controller
from asterisk_logs.controllers.footspace import FootSpaceController
from asterisk_logs.errors import ParameterError
from asterisk_logs.gait.climb import PHASES, ClimbGait, GaitParams
from asterisk_logs.lift import (
    LIFT_STEP_M,
    SETTLE_SAMPLES,
    STILL_SAMPLES,
    lift_moves,
    lift_step_m,
)

__all__ = ["SCENARIOS", "Scenario", "climb", "hold", "make_scenario", "paper_lift", "prepare"]


@dataclass(frozen=True)
class Scenario:
    """A named schedule of d_move [m per sample], one entry per control tick.

    ``lift_start``/``lift_end``: the first and one-past-last tick with the body moving (equal
    if it never moves); ``rise_m`` the body rise the schedule asks for.
    """

    name: str
    d_move: tuple[float, ...]
    lift_start: int
    lift_end: int
    period_ns: int = CONTROL_PERIOD_NS
    #: Phase names when a gait reports the phase itself (the controller state's ``phase``).
    phase_names: tuple[str, ...] | None = None
    #: Rungs the body climbs (a simulated ladder needs that many above the start).
    rungs: int = 1

    @property
    def phases(self) -> tuple[str, ...]:
        """Names of the phases :meth:`phase` returns (hold: one; lifts: still, lift, settle)."""
        if self.phase_names is not None:
            return self.phase_names
        if self.lift_start >= self.ticks:
            return (self.name,)
        return ("still", "lift", "settle")

    def phase(self, tick: int) -> int:
        """Index into :attr:`phases` of the phase ``tick`` is in (a gait's: see its state)."""
        if self.phase_names is not None:
            return 0
        if self.lift_start >= self.ticks or tick < self.lift_start:
            return 0
        return 1 if tick < self.lift_end else 2

    @property
    def ticks(self) -> int:
        """Number of control ticks."""
        return len(self.d_move)

    @property
    def duration_s(self) -> float:
        """Length of the schedule [s]."""
        return self.ticks * self.period_ns * 1e-9

    @property
    def rise_m(self) -> float:
        """Body rise the schedule commands (-Σ d_move) [m]."""
        return -math.fsum(self.d_move)


def hold(duration_s: float = 5.0) -> Scenario:
    """Hang and balance for ``duration_s`` seconds."""
    if not 0 < duration_s <= 3600:
        raise ParameterError(f"duration {duration_s} s", "give 0 < duration <= 3600 s")
    ticks = max(1, round(duration_s / (CONTROL_PERIOD_NS * 1e-9)))
    return Scenario("hold", (0.0,) * ticks, lift_start=ticks, lift_end=ticks)


def paper_lift(rung_spacing_m: float, step_m: float = LIFT_STEP_M) -> Scenario:
    """Paper IV-D: 200 still samples, then ``step_m`` per sample until the body rose l."""
    if not step_m < 0:
        raise ParameterError(f"lift step {step_m} m per sample", "give a negative step (rise)")
    moves = lift_moves(rung_spacing_m, step_m)
    schedule = (0.0,) * STILL_SAMPLES + moves + (0.0,) * SETTLE_SAMPLES
    start = STILL_SAMPLES
    return Scenario("paper-lift", schedule, lift_start=start, lift_end=start + len(moves))


def make_scenario(
    name: str, controller: Controller, rung_spacing_m: float, duration_s: float | None = None
) -> Scenario:
    """The scenario ``name`` for ``controller`` (the previous method lifts at 0.067 m/s)."""
    if duration_s is not None and not (math.isfinite(duration_s) and 0 < duration_s <= 3600):
        raise ParameterError(f"duration {duration_s} s", "give 0 < duration <= 3600 s")
    if name == "hold":
        return hold(5.0 if duration_s is None else duration_s)
    if name == "paper-lift":
        scenario = paper_lift(rung_spacing_m, lift_step_m(controller))
        if duration_s is not None:
            ticks = max(1, round(duration_s / (CONTROL_PERIOD_NS * 1e-9)))
            scenario = Scenario(
                scenario.name,
                scenario.d_move[:ticks],
                min(scenario.lift_start, ticks),
                min(scenario.lift_end, ticks),
            )
        return scenario
    if name == "climb":
        raise ParameterError("scenario 'climb' needs its gait", "use scenarios.prepare()")
    raise ParameterError(f"unknown scenario {name!r}", f"choose one of {', '.join(SCENARIOS)}")


#: Control ticks a climb may take per rung before the run ends anyway (about 2 min; a cycle
#: takes 35-60 s).
CLIMB_TICKS_PER_RUNG = 7000


def climb(rungs: int, duration_s: float | None = None) -> Scenario:
    """The climbing gait's budget of ticks for ``rungs`` lifts (``duration_s`` caps it)."""
    if not 1 <= rungs <= 20:
        raise ParameterError(f"--rungs {rungs}", "give 1..20 rungs")
    ticks = rungs * CLIMB_TICKS_PER_RUNG
    if duration_s is not None:
        ticks = min(ticks, max(1, round(duration_s / (CONTROL_PERIOD_NS * 1e-9))))
    return Scenario("climb", (0.0,) * ticks, 0, ticks, phase_names=PHASES, rungs=rungs)


def prepare(  # noqa: PLR0917 (the CLI's arguments)
    name: str,
    controller: Controller,
    rung_spacing_m: float,
    duration_s: float | None = None,
    rungs: int = 3,
    gait_overrides: dict[str, str] | None = None,
) -> tuple[Scenario, Controller]:
    """The scenario ``name`` and the controller that runs it: for ``climb``, the gait around
    ``controller`` (a force-distribution controller), else ``controller`` itself."""
    if name != "climb":
        return make_scenario(name, controller, rung_spacing_m, duration_s), controller
    if not isinstance(controller, FootSpaceController):
        raise ParameterError(
            f"controller {controller.name!r} cannot run the climbing gait",
            "give a controller derived from FootSpaceController (proposed, previous or a "
            "subclass of them)",
        )
    params = GaitParams(rungs=rungs).with_overrides(gait_overrides or {})
    return climb(int(params.rungs), duration_s), ClimbGait(controller, params)


#: Scenario names the CLI offers.
SCENARIOS = ("hold", "paper-lift", "climb")
