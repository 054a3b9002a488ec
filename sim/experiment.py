"""Run a scenario on the simulated robot and summarise it (``asterisk sim``).

The summary keeps what the paper reports (IV-D, IV-E) and what the simulator alone knows:
the body's true rise, whether it fell, the true hook forces against the position-error force
signal.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from asterisk_logs.analysis.forces import foot_forces
from asterisk_logs.backend import Compliance
from asterisk_logs.controllers.base import Controller
from asterisk_logs.controllers.capabilities import gait_of
from asterisk_logs.errors import AsteriskError
from asterisk_logs.geometry import N_LEGS, UPPER_LEGS, RobotModel
from asterisk_logs.kinematics import BoolArray, FloatArray, IntArray
from asterisk_logs.loop import Observer, RunOutcome, TickEvent, run
from asterisk_logs.phases import GaitPhase
from asterisk_logs.scenarios import Scenario
from sim.backend import SimBackend, Truth
from sim.mjcf import HookShape, Scene, scene_for, scene_rungs
from sim.perturb import Perturbation, draw
from sim.servo import ServoModel

__all__ = [
    "SETTLE_S",
    "FallDetector",
    "SetupError",
    "SimRun",
    "TickLog",
    "in_u",
    "rung_offsets",
    "settle_hanging",
    "simulate",
]

#: Time the robot hangs with the servos holding the start posture before a run [s].
SETTLE_S = 1.0


@dataclass
class FallDetector:
    """Ends a run when the robot has lost its hold (simulator truth).

    Fallen: the body tilts more than ``max_tilt_deg``, or sinks more than ``max_sink_m`` below
    its start, or no hook has touched a rung for ``max_free_s``. (A body that does not rise as
    commanded has not fallen: the summary's rise_m shows it.)
    """

    backend: SimBackend
    z0: float
    max_tilt_deg: float = 30.0
    max_sink_m: float = 0.08
    max_free_s: float = 0.3
    _free_ticks: int = 0
    last_truth: Truth | None = None

    def __call__(self, event: TickEvent) -> str | None:
        truth = self.backend.truth()
        self.last_truth = truth
        if math.degrees(truth.tilt_rad) > self.max_tilt_deg:
            return f"fell: body tilted {math.degrees(truth.tilt_rad):.0f} deg"
        if truth.body_pos[2] < self.z0 - self.max_sink_m:
            return f"fell: body {(self.z0 - truth.body_pos[2]) * 1e3:.0f} mm below its start"
        self._free_ticks = 0 if (truth.hook_rung >= 0).any() else self._free_ticks + 1
        if self._free_ticks * self.backend.period_ns * 1e-9 > self.max_free_s:
            return "fell: no hook on a rung"
        return None


@dataclass
class TickLog:
    """Per-tick arrays collected for the summary (ticks first)."""

    events: list[TickEvent] = field(default_factory=list)

    def __call__(self, event: TickEvent) -> str | None:
        self.events.append(event)
        return None


@dataclass(frozen=True)
class SimRun:
    """A finished simulation: its outcome, the per-tick log and the summary."""

    scene: Scene
    scenario: Scenario
    controller: Controller
    outcome: RunOutcome
    log: TickLog
    truth: list[Truth]
    summary: dict[str, Any]


def simulate(
    model: RobotModel,
    controller: Controller,
    scenario: Scenario,
    *,
    realistic: bool = False,
    settle_s: float = SETTLE_S,
    observers: Sequence[Observer] = (),
    seed: int | None = None,
    perturbation: Perturbation | None = None,
    compliance: Compliance | None = None,
    hook: HookShape | None = None,
) -> SimRun:
    """Run ``scenario`` with ``controller`` on the simulated robot and summarise it.

    The robot first hangs for ``settle_s`` with the servos holding the start posture (the
    controller off), as a real experiment starts from a robot already hanging still.
    ``seed`` (>= 1) perturbs the world (:mod:`sim.perturb`), or ``perturbation`` gives the
    drawn values themselves (a log's); neither: the nominal world. ``compliance`` (the servos'
    margin, slope and punch) and ``hook`` (the U's shape): None, the defaults.
    """
    if seed is not None and perturbation is None:
        perturbation = draw(seed, scene_rungs(scenario.rungs))
    servo = ServoModel(
        model.stall_torque_nm, compliance=compliance or Compliance(), realistic=realistic
    )
    scene = scene_for(model, servo, scenario.rungs, perturbation, hook)
    backend = SimBackend(scene)
    z0 = settle_hanging(backend, settle_s)
    fall = FallDetector(backend, z0)
    log = TickLog()
    truths: list[Truth] = []

    def watch(event: TickEvent) -> str | None:
        # Log the tick and its truth first, so that a falling tick is in the summary too.
        log(event)
        reason = fall(event)
        assert fall.last_truth is not None
        truths.append(fall.last_truth)
        return reason

    outcome = run(backend, controller, scenario, [watch, *observers])
    summary = summarise(scene, scenario, controller, outcome, log, truths, z0)
    summary["perturbation"] = None if perturbation is None else perturbation.to_dict()
    summary["sim_time_s"] = backend.t_ns * 1e-9
    summary["rtf"] = round(backend.t_ns * 1e-9 / outcome.wall_s, 1) if outcome.wall_s > 0 else None
    return SimRun(scene, scenario, controller, outcome, log, truths, summary)


class SetupError(AsteriskError):
    """The simulated robot cannot start the experiment."""


def settle_hanging(backend: SimBackend, settle_s: float) -> float:
    """Let the robot hang still for ``settle_s``; return its body height [m].

    Raises :class:`SetupError` if it did not stay hooked (a start posture that cannot hold).
    """
    backend.settle(settle_s)
    truth = backend.truth()
    # Before any physics step the hooks are clear of their rungs (no contact yet).
    unhooked = settle_s > 0 and not np.any(truth.hook_rung >= 0)
    if math.degrees(truth.tilt_rad) > FallDetector.max_tilt_deg or unhooked:
        raise SetupError(
            f"the robot did not stay hooked in the start posture (tilt "
            f"{math.degrees(truth.tilt_rad):.0f} deg, hooks on rungs {truth.hook_rung.tolist()})",
            "check the geometry file and the rung spacing",
        )
    return float(truth.body_pos[2])


def _legs(mask: FloatArray) -> list[int]:
    return [int(i) for i in np.flatnonzero(mask)]


def summarise(  # noqa: PLR0917 (one record of a run)
    scene: Scene,
    scenario: Scenario,
    controller: Controller,
    outcome: RunOutcome,
    log: TickLog,
    truths: list[Truth],
    z0: float,
) -> dict[str, Any]:
    """The ``asterisk sim --json`` summary (units in the key names)."""
    states = [e.state for e in log.events if e.state is not None]
    if not states or not truths:
        return {
            "scenario": scenario.name,
            "controller": controller.name,
            "fell": outcome.stop_reason is not None and outcome.stop_reason.startswith("fell"),
            "fell_at_s": 0.0,
            "stop_reason": outcome.stop_reason,
            "ticks": outcome.ticks,
        }
    E = np.array([s.E for s in states])
    e_z = np.array([s.e[:, 2] for s in states])
    s_z = np.array([s.s_z for s in states])
    effort = np.array([e.reading.effort for e in log.events])
    peak_per_tick = np.abs(effort).max(axis=(1, 2))
    stall = scene.servo.stall_torque_nm
    fell = outcome.stop_reason is not None and outcome.stop_reason.startswith("fell")
    period_s = scenario.period_ns * 1e-9
    sim_s = outcome.ticks * period_s
    last = len(states) - 1
    start = min(scenario.lift_start, last)
    end = min(max(scenario.lift_end - 1, 0), last)
    still_end = min(scenario.lift_start, len(states)) - 1
    proxy = force_proxy(scene.model, log, truths, scene.servo)
    return {
        "scenario": scenario.name,
        "controller": controller.name,
        "servo": "realistic" if scene.servo.realistic else "ideal",
        "fell": fell,
        "fell_at_s": (
            outcome.stop_tick * period_s if fell and outcome.stop_tick is not None else None
        ),
        "stop_reason": outcome.stop_reason,
        "ticks": outcome.ticks,
        "sim_time_s": sim_s,
        "rise_m": float(truths[-1].body_pos[2] - z0),
        "commanded_rise_m": -math.fsum(st.d_move for st in states),
        "peak_E_mm": (E.max(axis=0) * 1e3).round(2).tolist(),
        "peak_ez_mm": (np.abs(e_z).max(axis=0) * 1e3).round(2).tolist(),
        "E_end_of_still_mm": (E[still_end] * 1e3).round(2).tolist() if still_end >= 0 else None,
        "sz_active_start": _legs(s_z[start] > 0),
        "sz_active_end": _legs(s_z[end] > 0),
        "peak_torque_Nm": round(float(np.abs(effort).max()), 3),
        "saturated_fraction": round(float(np.mean(peak_per_tick >= 0.98 * stall)), 4),
        "hooks_end": truths[-1].hook_rung.tolist(),
        "unreachable_ticks": np.sum([~s.reachable for s in states], axis=0).tolist(),
        "force_proxy": proxy,
        "saturated_servo_max_fraction": round(
            float(np.mean(np.abs(effort) >= 0.98 * stall, axis=0).max()), 4
        ),
        "wall_s": round(outcome.wall_s, 3),
        "rtf": round(sim_s / outcome.wall_s, 1) if outcome.wall_s > 0 else None,
    } | _climb_summary(scene, controller, states, truths)


def rung_offsets(scene: Scene, truth: Truth) -> tuple[FloatArray, IntArray]:
    """Where the axis of the rung nearest each hook lies from the hook's centre, in the plane
    across the rungs: (6, 2) [m], ``along`` the U towards its base (the supporting direction)
    and ``across`` it, and (6,) that rung's index. A seated hook holds its rung within the U's
    play of its centre; a hook resting a prong's outside on the rung has it a prong's reach (to
    the rod's axis) plus the rod's and the rung's radii across (21.2 mm)."""
    along_dir = truth.hook_base - truth.hook_centre
    along_dir /= np.linalg.norm(along_dir, axis=1, keepdims=True)
    across_dir = np.column_stack((-along_dir[:, 1], along_dir[:, 0]))
    rungs = scene.rung_sections(truth.hook_y)  # (6, n, 2): each rung in each hook's plane
    rel = rungs - truth.hook_centre[:, None, :]  # (6, n, 2)
    nearest = np.argmin(np.einsum("lnk,lnk->ln", rel, rel), axis=1)
    r = rel[np.arange(N_LEGS), nearest]
    along = np.einsum("lk,lk->l", r, along_dir)
    across = np.einsum("lk,lk->l", r, across_dir)
    return np.column_stack((along, across)), nearest.astype(np.int64)


def in_u(scene: Scene, rung_offset: FloatArray) -> BoolArray:
    """Per hook: the nearest rung's axis lies inside the U (between the prongs' axes, and
    between the base and the line of the tips), not beside a prong or past the tips.

    ``rung_offset`` (6, 2) [m] from :func:`rung_offsets`. A hook that rests a prong's
    outside on a rung touches it, yet holds nothing: the rung is a prong's reach plus its radius
    across (21 mm with the packaged hook), against at most the U's play (2.5 mm) when seated.
    """
    hook = scene.hook
    reach = 0.5 * scene.model.ladder.rung_diameter_m + hook.gap_m + hook.rod_radius_m
    along, across = rung_offset[:, 0], rung_offset[:, 1]
    return np.asarray((np.abs(across) < reach) & (along > -reach * hook.depth) & (along < reach))


def _climb_summary(
    scene: Scene, controller: Controller, states: list[Any], truths: list[Truth]
) -> dict[str, Any]:
    """For the climbing gait: rungs climbed, and every hook seated on its rung at each lift's
    start after the legs were moved (simulator truth: the rung it should hold lies in its U,
    :func:`in_u`)."""
    gait = gait_of(controller)
    if gait is None:
        return {}
    checks: list[dict[str, Any]] = []
    for t in range(1, min(len(states), len(truths))):
        before, now = states[t - 1].phase, states[t].phase
        if now == GaitPhase.LIFT and before != GaitPhase.LIFT:
            checks.append(lift_hook_check(scene, truths[t], t, len(checks) + 1))
    return {
        "rungs_climbed": int(gait.rungs_climbed),
        "hooks_seated_right": hooks_seated_right(checks),
        "hook_checks": checks,
        "gait_stop": gait.stop_reason,
    }


def lift_hook_check(scene: Scene, truth: Truth, tick: int, moves: int) -> dict[str, Any]:
    """At the start of a lift after ``moves`` rounds of leg transfers (1, 2, ...; the first
    lift starts from the start posture): the rung each hook should hold, the rung it touches
    (-1: none), whether its nearest rung lies in its U (:func:`in_u`), and the rung it holds
    so (-1: none). A hook loose in its U's play touches nothing at that instant and still
    holds its rung: the contact comes and goes with the last bits of a float, the U's play
    (2.5 mm) and the prongs (21 mm) do not."""
    expected = [scene.lower_rung + moves + (1 if leg in UPPER_LEGS else 0) for leg in range(N_LEGS)]
    offsets, nearest = rung_offsets(scene, truth)
    inside = in_u(scene, offsets)
    return {
        "tick": tick,
        "expected": expected,
        "touching": truth.hook_rung.tolist(),
        "in_u": inside.tolist(),
        "holding": np.where(inside, nearest, -1).tolist(),
    }


def hooks_seated_right(checks: list[dict[str, Any]]) -> bool | None:
    """Every hook holds the rung it should in its U at every check; None: no check."""
    if not checks:
        return None
    return all(c["expected"] == c["holding"] for c in checks)


def force_proxy(
    model: RobotModel, log: TickLog, truths: list[Truth], servo: ServoModel
) -> dict[str, Any]:
    """How well the position-error force signal tracks the true hook forces, per leg.

    ``jacobian``: the foot force a real robot can compute from its servo position errors: the
    servo's torque law (ideal: kp·(q_goal - q) saturated at the stall torque; realistic: dead
    band and punch on the encoder counts) through the leg Jacobian, f = -J^-T τ, against the
    true force (body frame), over the ticks the hook touches a rung and the leg is not within
    :data:`~asterisk_logs.analysis.forces.SINGULAR_M` of a singular posture (J^-T amplifies
    errors there; the count is reported): RMS error [N] and R² per leg. ``ez_r2``: R² of the
    paper's scalar signal, the foot error e_z, as a linear predictor of the true vertical force.
    """
    events = log.events
    n = min(len(events), len(truths))
    if n < 3:
        return {"jacobian_rms_N": None, "jacobian_r2": None, "ez_r2": None, "singular_ticks": None}
    q = np.array([e.reading.q for e in events[1:n]])
    goal = np.array([e.q_cmd for e in events[: n - 1]])  # the goal in force while q was reached
    if servo.realistic:
        tau = servo.torque(goal, q)
    else:
        tau = np.clip(servo.kp * (goal - q), -servo.stall_torque_nm, servo.stall_torque_nm)
    f_est, regular = foot_forces(model, q, tau)
    rot = np.array([_quat_to_mat(t.body_quat) for t in truths[1:n]])
    f_true = np.einsum("tji,tlj->tli", rot, np.array([t.foot_force for t in truths[1:n]]))
    touching = np.array([t.hook_rung >= 0 for t in truths[1:n]])
    e_z = np.array([e.state.e[:, 2] if e.state is not None else np.zeros(6) for e in events[1:n]])
    rms: list[float | None] = []
    r2: list[float | None] = []
    ez_r2: list[float | None] = []
    for leg in range(N_LEGS):
        on = touching[:, leg] & regular[:, leg]
        ez_r2.append(_r2_linear(e_z[touching[:, leg], leg], f_true[touching[:, leg], leg, 2]))
        if on.sum() < 3:
            rms.append(None)
            r2.append(None)
            continue
        err = f_est[on, leg] - f_true[on, leg]
        rms.append(round(float(np.sqrt(np.mean(np.sum(err * err, axis=-1)))), 3))
        var = np.sum((f_true[on, leg] - f_true[on, leg].mean(axis=0)) ** 2)
        r2.append(round(float(1.0 - np.sum(err * err) / var), 3) if var > 0 else None)
    return {
        "jacobian_rms_N": rms,
        "jacobian_r2": r2,
        "ez_r2": ez_r2,
        "singular_ticks": (~regular).sum(axis=0).tolist(),
    }


def _r2_linear(x: FloatArray, y: FloatArray) -> float | None:
    if len(x) < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return None
    c = np.corrcoef(x, y)[0, 1]
    return round(float(c * c), 3)


def _quat_to_mat(q: FloatArray) -> FloatArray:
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
