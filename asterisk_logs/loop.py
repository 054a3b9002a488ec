"""The control loop: one backend, one controller, one scenario; observers see every tick.

The same loop drives the simulation and the real robot. Per tick: read, step the controller with
the scenario's d_move, write the commands, tell the observers, wait for the next period. An
observer (recorder, summary, fall detector) may end the run by returning a reason; a controller
with a ``stop_reason`` (the climbing gait) ends it by setting one ("done": finished).

A reading with stale joints (a failed servo read) is not given to the controller: the last
commands are held for that tick and its d_move is not applied (observers see ``held=True``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from asterisk_logs.backend import Backend, Reading
from asterisk_logs.controllers.base import Controller, ControllerState
from asterisk_logs.kinematics import FloatArray
from asterisk_logs.scenarios import Scenario

__all__ = ["Observer", "RunOutcome", "TickEvent", "run"]


@dataclass(frozen=True)
class TickEvent:
    """One control tick as the observers see it."""

    tick: int
    reading: Reading
    d_move: float
    q_cmd: FloatArray
    state: ControllerState | None
    held: bool


#: Called after every tick; returns None to go on, or a reason to stop ("fell", ...).
Observer = Callable[[TickEvent], str | None]


@dataclass(frozen=True)
class RunOutcome:
    """How a run ended: ``ticks`` run, ``stop_reason`` (None: the scenario finished) and the
    tick it was given on, the wall-clock time the loop took [s]."""

    ticks: int
    stop_reason: str | None
    stop_tick: int | None
    wall_s: float
    held_ticks: int


def run(
    backend: Backend,
    controller: Controller,
    scenario: Scenario,
    observers: Sequence[Observer] = (),
) -> RunOutcome:
    """Run ``scenario`` on ``backend`` with ``controller`` (module docstring)."""
    t0 = time.perf_counter()
    reading = backend.read()
    controller.reset(reading.q)
    q_cmd = np.array(reading.q)
    held_ticks = 0
    ticks = 0
    for tick, d_move in enumerate(scenario.d_move):
        if tick:
            reading = backend.read()
        held = not reading.all_fresh
        if held:
            held_ticks += 1
            state = None
        else:
            q_cmd = controller.step(reading.q, d_move)
            state = controller.state
        backend.write(q_cmd)
        ticks = tick + 1
        event = TickEvent(tick, reading, d_move, q_cmd, state, held)
        for observe in observers:
            reason = observe(event)
            if reason is not None:
                return RunOutcome(ticks, reason, tick, time.perf_counter() - t0, held_ticks)
        # A gait ends the run itself: "done", or the fault that stopped it.
        ended = getattr(controller, "stop_reason", None)
        if ended is not None:
            reason = None if ended == "done" else str(ended)
            return RunOutcome(
                ticks, reason, tick if reason else None, time.perf_counter() - t0, held_ticks
            )
        backend.wait_period()
    return RunOutcome(ticks, None, None, time.perf_counter() - t0, held_ticks)
