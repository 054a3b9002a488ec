"""Experiment scenarios: the body motion d_move per control tick, shared by every backend.

* ``hold``: hang on two rungs and balance, d_move = 0.
* ``paper-lift``: paper IV-D. Start hooked in the posture before gait phase 5; 200 samples with
  d_move = 0, then d_move = -1 mm per sample until the body has risen one rung spacing. The
  previous method's reference moves at 0.067 m/s instead (IV-E.2), -1.18 mm per 17.6 ms sample.
  A settling tail of d_move = 0 follows, so the end state is not caught mid-motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from asterisk_logs.backend import CONTROL_PERIOD_NS
from asterisk_logs.controllers.base import Controller
from asterisk_logs.controllers.previous import ThreeLegController
from asterisk_logs.errors import ParameterError

__all__ = ["SCENARIOS", "Scenario", "hold", "make_scenario", "paper_lift"]

#: Paper IV-D: samples of d_move = 0 before the lift.
STILL_SAMPLES = 200
#: Paper IV-D: d_move of the proposed method during the lift [m per sample].
LIFT_STEP_M = -0.001
#: Paper IV-E.2: speed of the previous method's reference position [m/s].
PREVIOUS_SPEED_M_S = 0.067
#: Samples of d_move = 0 after the lift (ours: the body settles, ~1.8 s).
SETTLE_SAMPLES = 100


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

    @property
    def phases(self) -> tuple[str, ...]:
        """Names of the phases :meth:`phase` returns (hold: one; lifts: still, lift, settle)."""
        if self.lift_start >= self.ticks:
            return (self.name,)
        return ("still", "lift", "settle")

    def phase(self, tick: int) -> int:
        """Index into :attr:`phases` of the phase ``tick`` is in."""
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
    full = int(rung_spacing_m // -step_m)
    rest = rung_spacing_m - full * -step_m
    moves = [step_m] * full + ([-rest] if rest > 1e-12 else [])
    schedule = (0.0,) * STILL_SAMPLES + tuple(moves) + (0.0,) * SETTLE_SAMPLES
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
        step = LIFT_STEP_M
        if isinstance(controller, ThreeLegController):
            step = -PREVIOUS_SPEED_M_S * CONTROL_PERIOD_NS * 1e-9
        scenario = paper_lift(rung_spacing_m, step)
        if duration_s is not None:
            ticks = max(1, round(duration_s / (CONTROL_PERIOD_NS * 1e-9)))
            scenario = Scenario(
                scenario.name,
                scenario.d_move[:ticks],
                min(scenario.lift_start, ticks),
                min(scenario.lift_end, ticks),
            )
        return scenario
    raise ParameterError(f"unknown scenario {name!r}", f"choose one of {', '.join(SCENARIOS)}")


#: Scenario names the CLI offers.
SCENARIOS = ("hold", "paper-lift")
