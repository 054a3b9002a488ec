"""The free and forced replay runners: the controller stepped over a log's ticks.

Both run a controller as the control loop does (:func:`asterisk_logs.loop.step_checked`): its own
``step()`` when it overrides it, and an exception, commands that are not (6, 3) finite joint
angles or a non-finite state record stop the replay with a
:class:`~asterisk_logs.errors.ControllerError` naming the controller and the tick. A built-in
step (``FootSpaceController.step``, not overridden) runs on its float path (``advance``) in free
replay and vectorised (``forced``) in forced replay: the same numbers, checked the same way.
"""

from __future__ import annotations

import array
import gc
from collections.abc import Callable
from typing import TypeGuard

import numpy as np

from asterisk_logs.controllers.base import Controller
from asterisk_logs.controllers.capabilities import gait_of, restorable
from asterisk_logs.controllers.footspace import FootSpaceController
from asterisk_logs.controllers.state import STATE_SIZE, STATE_SLICES, ControllerState
from asterisk_logs.errors import AsteriskError, ControllerError
from asterisk_logs.kinematics import FloatArray
from asterisk_logs.loop import check_states, step_checked
from replay.errors import ReplayError
from replay.inputs import ReplayInputs

__all__ = ["FORCED_BLOCK", "Replayed", "check_measurements", "forced", "free", "own_step"]

#: Ticks per vectorised block of forced replay: fits the caches (measured best of 256-40,000).
FORCED_BLOCK = 2048
#: Where the joint commands sit in a state buffer.
Q_CMD = STATE_SLICES["q_cmd"]

#: (values (T, STATE_SIZE), e_zsum (T,), z_ref (T,), a gait's phase (T,) and roles (T, 6) or
#: None, the commands step() returned (T, 18)).
Replayed = tuple[
    FloatArray, FloatArray, FloatArray, np.ndarray | None, np.ndarray | None, FloatArray
]
#: A progress report: called with the ticks replayed so far.
Progress = Callable[[int], None]


def own_step(ctl: Controller) -> TypeGuard[FootSpaceController]:
    """Whether ``ctl`` runs the built-in step (neither ``step`` nor ``advance`` overridden), so
    that its float and vectorised paths compute what its ``step()`` would."""
    if not isinstance(ctl, FootSpaceController):
        return False
    cls: type[FootSpaceController] = type(ctl)
    return cls.step is FootSpaceController.step and cls.advance is FootSpaceController.advance


def check_measurements(inputs: ReplayInputs) -> None:
    """Refuse a log whose logged joint angles or d_move hold a NaN or an infinity."""
    q = inputs.q.reshape(len(inputs.q), -1)
    ok = np.isfinite(q).all(axis=1) & np.isfinite(inputs.d_move)
    if ok.all():
        return
    t = int(np.flatnonzero(~ok)[0])
    bad = [f"leg {i // 3} joint {i % 3} = {v}" for i, v in enumerate(q[t]) if not np.isfinite(v)]
    raise ReplayError(
        f"{inputs.log.path}: the measurement of tick {int(inputs.tick[t])} is not finite "
        f"({(bad or [f'd_move = {inputs.d_move[t]}'])[0]})",
        "the control loop gives a controller only finite readings: record the run again",
    )


def _raised(ctl: Controller | FootSpaceController, err: Exception, where: str) -> ControllerError:
    first = next(iter(str(err).splitlines()), "")
    return ControllerError(
        f"controller {type(ctl).__qualname__} ({ctl.name}) raised {type(err).__name__} "
        f"{where}: {first}",
        "fix the controller's step methods (a division by zero, a missing case)",
    )


def _done(ticks: int) -> None:
    """The default progress report: none."""


#: Ticks between two progress reports of a replay.
PROGRESS_EVERY = 4096


def _stepped(inputs: ReplayInputs, ctl: Controller, progress: Progress = _done) -> Replayed:
    """Free replay through the controller's own ``step()``, tick after tick."""
    n = len(inputs.q)
    values = np.empty((n, STATE_SIZE))
    e_zsum = np.empty(n)
    z_ref = np.empty(n)
    commands = np.empty((n, 18))
    gait = gait_of(ctl)
    phase = np.zeros(n, dtype=np.uint8) if gait is not None else None
    role = np.zeros((n, 6), dtype=np.uint8) if gait is not None else None
    for t in range(n):
        if t % PROGRESS_EVERY == 0:
            progress(t)
        q_cmd, st = step_checked(ctl, int(inputs.tick[t]), inputs.q[t], float(inputs.d_move[t]))
        values[t], e_zsum[t], z_ref[t] = st.values, st.e_zsum, st.z_ref
        commands[t] = q_cmd.ravel()
        if phase is not None and role is not None and st.phase is not None and st.role:
            phase[t] = st.phase
            role[t] = st.role
        ended = gait.stop_reason if gait is not None else None
        if ended is not None and t + 1 < n:
            raise ReplayError(
                f"the gait ended at tick {t} ({ended}), the log goes on to {n - 1}",
                "the changed controller climbs differently on these measurements: compare "
                "it closed loop with --mode resim",
            )
    progress(n)
    return values, e_zsum, z_ref, phase, role, commands


def free(inputs: ReplayInputs, ctl: Controller, progress: Progress = _done) -> Replayed:
    """Free replay (see :mod:`replay.replay`); ``progress(ticks done)`` now and then."""
    check_measurements(inputs)
    n = len(inputs.q)
    ctl.reset(inputs.q[0])
    if not own_step(ctl):
        return _stepped(inputs, ctl, progress)
    advance = ctl.advance
    # The step's own float path, the angles flattened once, the results gathered in one buffer.
    flat = array.array("d")
    sums: list[float] = []
    refs: list[float] = []
    # The loop allocates only short-lived lists: the cyclic GC would rescan the 18-float rows
    # of the whole log at every collection for nothing (measured: 385x -> 520x real time).
    finite = True  # check_measurements
    enabled = gc.isenabled()
    gc.disable()
    try:
        rows = inputs.q.reshape(n, -1).tolist()
        moves = inputs.d_move.tolist()
        for i in range(0, n, PROGRESS_EVERY):
            progress(i)
            chunk = zip(rows[i : i + PROGRESS_EVERY], moves[i : i + PROGRESS_EVERY], strict=True)
            for q, d_move in chunk:
                v, s, r = advance(q, d_move, finite)
                flat.extend(v)
                sums.append(s)
                refs.append(r)
        progress(n)
    except AsteriskError:
        raise
    except Exception as err:  # an overridden step method (update, force_margin, ...)
        raise _raised(ctl, err, f"at tick {int(inputs.tick[len(sums)])}") from err
    finally:
        if enabled:
            gc.enable()
    values = np.frombuffer(flat, dtype=np.float64).reshape(n, STATE_SIZE)
    e_zsum, z_ref = np.array(sums), np.array(refs)
    check_states(ctl, inputs.tick, values, e_zsum, z_ref)
    return values, e_zsum, z_ref, None, None, values[:, Q_CMD]


def forced(inputs: ReplayInputs, ctl: Controller, progress: Progress = _done) -> Replayed:
    """Forced replay (see :mod:`replay.replay`): vectorised for a built-in step, else the
    controller restored from each logged record and its own ``step()`` run."""
    if gait_of(ctl) is not None:
        raise ReplayError(
            f"{inputs.log.path} is a climb: forced replay restores a controller from each "
            "logged record, and the gait's memory (swing paths, tries) is not in it",
            "replay climbs with --mode free or --mode resim",
        )
    check_measurements(inputs)
    n = len(inputs.q)
    # Tick 0: from reset, as the recording did.
    ctl.reset(inputs.q[0])
    q_cmd0, first = step_checked(ctl, int(inputs.tick[0]), inputs.q[0], float(inputs.d_move[0]))
    if n == 1:
        return (
            first.values[None].copy(),
            np.array([first.e_zsum]),
            np.array([first.z_ref]),
            None,
            None,
            q_cmd0.reshape(1, 18),
        )
    if own_step(ctl):
        return _vectorised(inputs, ctl, first, progress)
    back = restorable(ctl)
    if back is None:
        raise ReplayError(
            f"controller {type(ctl).__qualname__} ({ctl.name}) has no restore(state)",
            "forced replay restores the controller from each logged record: give it a "
            "restore method (asterisk_logs.controllers.capabilities.Restorable), or replay "
            "with --mode free",
        )
    # A controller without a vectorised path, or with its own step(): restore and step.
    values = np.empty((n, STATE_SIZE))
    e_zsum = np.empty(n)
    z_ref = np.empty(n)
    commands = np.empty((n, 18))
    values[0], e_zsum[0], z_ref[0] = first.values, first.e_zsum, first.z_ref
    commands[0] = q_cmd0.ravel()
    for t in range(1, n):
        if t % PROGRESS_EVERY == 0:
            progress(t)
        if isinstance(ctl, FootSpaceController):  # it remembers its start (tick 0)
            ctl.restore(_state(inputs, t - 1), start=first)
        else:  # a user's Controller need not
            back.restore(_state(inputs, t - 1))
        q_cmd, st = step_checked(ctl, int(inputs.tick[t]), inputs.q[t], float(inputs.d_move[t]))
        values[t], e_zsum[t], z_ref[t] = st.values, st.e_zsum, st.z_ref
        commands[t] = q_cmd.ravel()
    progress(n)
    return values, e_zsum, z_ref, None, None, commands


def _vectorised(
    inputs: ReplayInputs,
    ctl: FootSpaceController,
    first: ControllerState,
    progress: Progress = _done,
) -> Replayed:
    n = len(inputs.q)
    p_d = inputs.values[:-1, STATE_SLICES["p_d"]].reshape(-1, 6, 3)
    # The measured feet and supporting directions of each tick are in its logged state.
    p = inputs.values[1:, STATE_SLICES["p"]].reshape(-1, 6, 3)
    s_d = inputs.values[1:, STATE_SLICES["s_d"]].reshape(-1, 6, 2)
    # In blocks that stay in the CPU caches: the elementwise passes are memory bound.
    args = (inputs.q[1:], p_d, inputs.z_ref[:-1], inputs.d_move[1:], p, s_d)
    since = inputs.tick[1:].astype(np.float64)  # samples since the reset at tick 0
    full = np.empty((n, STATE_SIZE + 2))
    full[0, :STATE_SIZE] = first.values
    full[0, STATE_SIZE:] = (first.e_zsum, first.z_ref)
    for i in range(0, n - 1, FORCED_BLOCK):
        progress(i)
        block = slice(i, i + FORCED_BLOCK)
        try:
            q, p_d_prev, z_ref_prev, d_move, p_now, s_d_now = (a[block] for a in args)
            ctl.forced(
                q,
                p_d_prev,
                z_ref_prev,
                d_move,
                p_now,
                s_d_now,
                out=full[1 + i : 1 + i + FORCED_BLOCK],
                since_reset=since[block],
            )
        except AsteriskError:
            raise
        except Exception as err:  # an overridden step method, on (T, 6) arrays
            last = int(inputs.tick[min(i + FORCED_BLOCK, n - 1)])
            raise _raised(
                ctl, err, f"in forced replay of ticks {int(inputs.tick[1 + i])}-{last}"
            ) from err
    progress(n)
    values, e_zsum, z_ref = full[:, :STATE_SIZE], full[:, STATE_SIZE], full[:, STATE_SIZE + 1]
    check_states(ctl, inputs.tick, values, e_zsum, z_ref)
    return values, e_zsum, z_ref, None, None, values[:, Q_CMD]


def _state(inputs: ReplayInputs, t: int) -> ControllerState:
    return ControllerState(
        tick=int(inputs.tick[t]),
        values=np.array(inputs.values[t]),
        f_x1=0.0,
        f_x2=0.0,
        e_zsum=float(inputs.e_zsum[t]),
        d_move=float(inputs.d_move[t]),
        z_ref=float(inputs.z_ref[t]),
    )
