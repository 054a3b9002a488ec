"""The simulated robot's part of a recording: MuJoCo backend, fall detector, ground truth."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Unpack

from asterisk_logs.backend import Compliance
from asterisk_logs.controllers.base import Controller
from asterisk_logs.controllers.capabilities import gait_of
from asterisk_logs.geometry import RobotModel
from asterisk_logs.log import schema
from asterisk_logs.loop import RunOutcome, TickEvent
from asterisk_logs.phases import GaitPhase
from asterisk_logs.scenarios import Scenario
from recorder.record import BaseRecording, RecordOptions, RecordResult, record_run
from sim.backend import SimBackend
from sim.experiment import (
    SETTLE_S,
    FallDetector,
    hooks_seated_right,
    lift_hook_check,
    settle_hanging,
)
from sim.mjcf import HookShape, scene_for
from sim.perturb import Perturbation
from sim.servo import ServoModel

__all__ = ["SimRecording", "record_sim"]


class SimRecording(BaseRecording):
    """A recording on the simulated robot: it hangs still for :data:`SETTLE_S` first, a fall
    ends the run, and the log gets the simulator's truth (/sim/contact_forces), the ``sim``
    metadata record (servo model, settle time, a seeded world's draw, a compliance or hook
    other than the defaults) and the MJCF model."""

    name = "sim"
    topics = schema.SIM_TOPICS

    def __init__(
        self,
        model: RobotModel,
        scenario: Scenario,
        realistic: bool = False,
        perturbation: Perturbation | None = None,
        *,
        compliance: Compliance | None = None,
        hook: HookShape | None = None,
    ) -> None:
        self.realistic = realistic
        self.perturbation = perturbation
        self.compliance, self.hook = compliance, hook
        servo = ServoModel(
            model.stall_torque_nm, compliance=compliance or Compliance(), realistic=realistic
        )
        scene = scene_for(model, servo, scenario.rungs, perturbation, hook)
        self.backend = self.sim = SimBackend(scene)
        self.fall = FallDetector(self.sim, settle_hanging(self.sim, SETTLE_S))
        self.truth = lambda: self.fall.last_truth
        #: A climb's hooks at each lift's start after the legs moved (simulator truth).
        self.hook_checks: list[dict[str, Any]] = []
        self._phase: int | None = None

    def metadata(self) -> dict[str, dict[str, str]]:
        """The ``sim`` record."""
        info = {"servo": "realistic" if self.realistic else "ideal", "settle_s": str(SETTLE_S)}
        if self.perturbation is not None:
            info["seed"] = str(self.perturbation.seed)
            info["perturbation"] = self.perturbation.to_json()
        if self.compliance is not None:  # margin, slope, punch [counts]
            c = self.compliance
            info["compliance"] = f"{c.margin},{c.slope},{c.punch}"
        if self.hook is not None:
            info["hook_gap_m"] = repr(self.hook.gap_m)
        return {"sim": info}

    def attachments(self) -> list[tuple[str, str, bytes]]:
        """The MJCF model simulated."""
        return [("model.mjcf.xml", "application/xml", self.sim.mjcf.encode())]

    def before_log(self, event: TickEvent) -> str | None:
        """The tick's ground truth, then the fall check (the falling tick is logged too); at
        a climb's lift start after the legs moved, where its hooks are."""
        stop = self.fall(event)
        phase = None if event.state is None else event.state.phase
        truth = self.fall.last_truth
        lifting = phase == GaitPhase.LIFT and self._phase not in (None, GaitPhase.LIFT)
        if lifting and truth is not None and event.tick > 0:
            moves = len(self.hook_checks) + 1
            self.hook_checks.append(lift_hook_check(self.sim.scene, truth, event.tick, moves))
        self._phase = phase
        return stop

    def is_fault(self, reason: str) -> bool:
        """A fall."""
        return reason.startswith("fell")

    def summary(self, outcome: RunOutcome, messages: int, controller: Controller) -> dict[str, Any]:
        """Ticks, stop reason, the body's true rise, messages, fall; a climb's rungs and stop;
        a seeded world's draw."""
        truth = self.fall.last_truth
        out: dict[str, Any] = {
            "ticks": outcome.ticks,
            "stop_reason": outcome.stop_reason,
            "rise_m": None if truth is None else float(truth.body_pos[2]) - self.fall.z0,
            "messages": messages,
            "fell": self.is_fault(outcome.stop_reason or "finished"),
        }
        gait = gait_of(controller)
        if gait is not None:  # a climb: how far it got, and why it stopped
            out["rungs_climbed"] = int(gait.rungs_climbed)
            out["gait_stop"] = gait.stop_reason
            out["hooks_seated_right"] = hooks_seated_right(self.hook_checks)
            out["hook_checks"] = self.hook_checks
        if self.perturbation is not None:
            out["perturbation"] = self.perturbation.to_dict()
        return out

    def close(self) -> None:
        """Nothing to release (the simulation is left as it ended)."""


def record_sim(
    model: RobotModel,
    controller: Controller,
    controller_ref: str,
    scenario: Scenario,
    out: str | Path,
    *,
    realistic: bool = False,
    perturbation: Perturbation | None = None,
    **options: Unpack[RecordOptions],
) -> RecordResult:
    """Run ``scenario`` in simulation and write its log to ``out``; ``perturbation``: the
    drawn world of a seed (:mod:`sim.perturb`), kept in the ``sim`` metadata record."""
    recording = SimRecording(model, scenario, realistic, perturbation)
    return record_run(recording, model, controller, controller_ref, scenario, out, **options)
