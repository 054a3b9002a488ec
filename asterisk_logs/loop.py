"""The control loop: one backend, one controller, one scenario; observers see every tick.

The same loop drives the simulation and the real robot. Per tick: read, step the controller with
the scenario's d_move, write the commands, tell the observers, wait for the next period. An
observer (recorder, summary, fall detector) may end the run by returning a reason; a
:class:`~asterisk_logs.controllers.capabilities.GaitController` (the climbing gait) ends it by
setting its ``stop_reason`` ("done": finished).

A reading with stale joints (a failed servo read) is not given to the controller: the last
commands are held for that tick and its d_move is not applied (observers see ``held=True``).

A controller that raises, returns commands that are not (6, 3) finite joint angles, or records a
non-finite state stops the run with a :class:`ControllerError` before the tick is written or
observed (:func:`step_checked`): a recorder's log then ends at the tick before, and is closed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from asterisk_logs.backend import Backend, Reading
from asterisk_logs.controllers.base import Controller, ControllerState
from asterisk_logs.controllers.capabilities import gait_of
from asterisk_logs.controllers.state import STATE_LAYOUT, STATE_SIZE
from asterisk_logs.errors import AsteriskError, ControllerError
from asterisk_logs.geometry import N_JOINTS, N_LEGS
from asterisk_logs.kinematics import FloatArray
from asterisk_logs.scenarios import Scenario

__all__ = [
    "ControllerError",
    "Observer",
    "RunOutcome",
    "TickEvent",
    "check_states",
    "run",
    "step_checked",
]

_FIX = "fix the controller's step methods (a division by zero, a missing case)"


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


def _name(controller: object) -> str:
    """'ClassName' or 'ClassName (name)': a user's subclass keeps its base's ``name``."""
    cls = type(controller).__qualname__
    name = getattr(controller, "name", None)
    return cls if name in (None, cls) else f"{cls} ({name})"


def _first_bad_field(values: FloatArray) -> str:
    """Name the first non-finite value of a state buffer: 'f_m[2] = nan'."""
    start = 0
    for field, shape in STATE_LAYOUT:
        size = math.prod(shape)
        part = values[start : start + size]
        bad = np.flatnonzero(~np.isfinite(part))
        if len(bad):
            at = np.unravel_index(int(bad[0]), shape)
            index = ", ".join(str(int(i)) for i in at)
            return f"{field}[{index}] = {part[bad[0]]}"
        start += size
    return "a value"


def check_states(
    controller: object,
    ticks: Sequence[int] | np.ndarray,
    values: FloatArray,
    e_zsum: FloatArray,
    z_ref: FloatArray,
) -> None:
    """Raise :class:`ControllerError` naming the first tick whose state record (rows of
    ``values`` (T, STATE_SIZE), ``e_zsum``, ``z_ref``) holds a NaN or an infinity."""
    rows = np.isfinite(values).all(axis=1) & np.isfinite(e_zsum) & np.isfinite(z_ref)
    if rows.all():
        return
    t = int(np.flatnonzero(~rows)[0])
    if not np.isfinite(values[t]).all():
        what = _first_bad_field(values[t])
    else:
        what = f"e_zsum = {e_zsum[t]}" if not math.isfinite(e_zsum[t]) else f"z_ref = {z_ref[t]}"
    raise ControllerError(
        f"controller {_name(controller)} computed a non-finite {what} at tick {int(ticks[t])}",
        _FIX,
    )


def step_checked(
    controller: Controller, tick: int, q: FloatArray, d_move: float
) -> tuple[FloatArray, ControllerState]:
    """``controller.step`` as the loop runs it: its commands (6, 3) and its state record.

    Raises :class:`ControllerError` (module docstring) naming the controller and the tick; a
    domain error the controller raises itself (an :class:`AsteriskError`) passes unchanged.
    """
    name = _name(controller)
    try:
        out = controller.step(q, d_move)
        state = controller.state
        q_cmd = np.asarray(out, dtype=np.float64)
    except AsteriskError:
        raise
    except Exception as err:
        first = next(iter(str(err).splitlines()), "")
        raise ControllerError(
            f"controller {name} raised {type(err).__name__} at tick {tick}: {first}", _FIX
        ) from err
    if q_cmd.shape != (N_LEGS, N_JOINTS):
        raise ControllerError(
            f"controller {name} returned commands of shape {q_cmd.shape} at tick {tick}",
            f"step() must return the ({N_LEGS}, {N_JOINTS}) joint angles [rad]",
        )
    if not np.isfinite(q_cmd).all():
        leg, joint = (int(i) for i in np.argwhere(~np.isfinite(q_cmd))[0])
        raise ControllerError(
            f"controller {name} returned a non-finite command at tick {tick} "
            f"(leg {leg} joint {joint} = {q_cmd[leg, joint]})",
            _FIX,
        )
    if not isinstance(state, ControllerState) or state.values.shape != (STATE_SIZE,):
        raise ControllerError(
            f"controller {name} has no state record after tick {tick} ({type(state).__name__})",
            "its state property must return the ControllerState of the last step",
        )
    check_states(
        controller, [tick], state.values[None], np.array([state.e_zsum]), np.array([state.z_ref])
    )
    return q_cmd, state


def run(
    backend: Backend,
    controller: Controller,
    scenario: Scenario,
    observers: Sequence[Observer] = (),
) -> RunOutcome:
    """Run ``scenario`` on ``backend`` with ``controller`` (module docstring)."""
    t0 = time.perf_counter()
    gait = gait_of(controller)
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
            q_cmd, state = step_checked(controller, tick, reading.q, d_move)
        backend.write(q_cmd)
        ticks = tick + 1
        event = TickEvent(tick, reading, d_move, q_cmd, state, held)
        for observe in observers:
            reason = observe(event)
            if reason is not None:
                return RunOutcome(ticks, reason, tick, time.perf_counter() - t0, held_ticks)
        # A gait ends the run itself: "done", or the fault that stopped it.
        ended = gait.stop_reason if gait is not None else None
        if ended is not None:
            reason = None if ended == "done" else str(ended)
            return RunOutcome(
                ticks, reason, tick if reason else None, time.perf_counter() - t0, held_ticks
            )
        backend.wait_period()
    return RunOutcome(ticks, None, None, time.perf_counter() - t0, held_ticks)
