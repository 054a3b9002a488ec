"""Record an experiment: the control loop with a log observer writing every channel.

``record_sim`` runs a scenario on the simulated robot and writes the MCAP log of
:mod:`asterisk_logs.log.schema`. SIGINT and SIGTERM stop the run between two ticks and finish
the file cleanly (summary, index); a controller stalled in a step does not reach the next tick,
so :data:`STALL_S` after the signal a watchdog thread finishes the file itself and ends the
process (exit 128 + the signal). The writer's timed flushes bound what a SIGKILL can lose.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any

from asterisk_logs import __version__
from asterisk_logs.backend import Backend
from asterisk_logs.controllers.base import Controller
from asterisk_logs.controllers.capabilities import gait_of
from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import kinematics
from asterisk_logs.log import schema
from asterisk_logs.log.encode import (
    ERROR,
    IDENTITY_POSE,
    INFO,
    WARN,
    ContactEncoder,
    JointStateEncoder,
    StateEncoder,
    TfEncoder,
    event_payload,
)
from asterisk_logs.log.writer import DEFAULT_FLUSH_INTERVAL_S, LogWriter
from asterisk_logs.loop import Observer, RunOutcome, TickEvent, run
from asterisk_logs.scenarios import Scenario

if TYPE_CHECKING:
    from sim.perturb import Perturbation

__all__ = ["LogObserver", "RecordResult", "record_sim", "run_metadata"]

#: Time a run has after SIGINT/SIGTERM to reach its next tick before the watchdog finishes the
#: log [s]: a tick is 17.6 ms, so this is a controller stalled in its step.
STALL_S = 2.0


class LogObserver:
    """A loop observer writing every channel of one tick; see :mod:`asterisk_logs.log.schema`.

    ``truth`` gives the simulator's ground truth of the tick (None on hardware).
    """

    def __init__(  # noqa: PLR0917 (what a log is made from)
        self,
        writer: LogWriter,
        backend: Backend,
        model: RobotModel,
        scenario: Scenario,
        truth: Callable[[], Any] | None = None,
        controller: Controller | None = None,
    ) -> None:
        self.writer = writer
        self.backend = backend
        self.scenario = scenario
        #: The controller whose gait events (``drain_events``) go to /events.
        self.controller = controller
        self.truth = truth
        self._joints = JointStateEncoder()
        self._state = StateEncoder()
        self._tf = TfEncoder(kinematics(model))
        self._contact = ContactEncoder()
        self._phase = -1
        #: Log time of the last tick written [ns].
        self.last_t_ns = 0

    def note(self, t_ns: int, level: int, text: str) -> None:
        """Write an event (phase change, fault, operator note)."""
        self.writer.write("/events", t_ns, event_payload(t_ns, level, text))

    def __call__(self, event: TickEvent) -> str | None:
        w = self.writer
        r = event.reading
        t = self.last_t_ns = r.t_ns
        state = event.state
        phase = self.scenario.phase(event.tick)
        if state is not None and state.phase is not None:  # a gait reports its phase
            phase = state.phase
        elif state is None and self._phase >= 0:
            phase = self._phase  # a held tick stays in the phase it is in
        if phase != self._phase:
            self._phase = phase
            self.note(t, INFO, f"phase {self.scenario.phases[phase]} at tick {event.tick}")
        gait = gait_of(self.controller)
        if gait is not None:
            for text in gait.drain_events():
                self.note(t, WARN if "fault" in text else INFO, text)
        w.write("/joint_states", t, self._joints.encode(t, r.q, r.dq, r.effort))
        w.write("/joint_commands", t, self._joints.encode(t, self.backend.last_sent, None, None))
        w.write("/joint_commands/requested", t, self._joints.encode(t, event.q_cmd, None, None))
        if event.state is not None:
            w.write("/controller/state", t, self._state.encode(t, event.state, phase, event.held))
        truth = self.truth() if self.truth is not None else None
        if truth is not None:
            pos, quat = truth.body_pos, truth.body_quat
            w.write(
                "/sim/contact_forces",
                t,
                self._contact.encode(t, truth.foot_force, truth.hook_rung, pos, quat),
            )
        else:
            pos, quat = IDENTITY_POSE
        w.write("/tf", t, self._tf.encode(t, r.q, pos, quat))
        w.tick_done()
        return None


def run_metadata(
    backend: str, scenario: Scenario, controller: Controller, ref: str, seed: int
) -> dict[str, dict[str, str]]:
    """The metadata records of a run (schema, run, controller)."""
    p = controller.params
    out: dict[str, dict[str, str]] = {
        "schema": {"version": schema.SCHEMA_VERSION, "name": "asterisk-logs"},
        "run": {
            "backend": backend,
            "scenario": scenario.name,
            "software_version": __version__,
            "start_wall_time_ns": str(time.time_ns()),
            "seed": str(seed),
            "period_ns": str(scenario.period_ns),
            "phases": json.dumps(list(scenario.phases)),
            "d_move_m": json.dumps(list(scenario.d_move)),
            "lift_start": str(scenario.lift_start),
            "lift_end": str(scenario.lift_end),
            "rungs": str(scenario.rungs),
        },
        "controller": {
            "ref": ref,
            "name": controller.name,
            "class": f"{type(controller).__module__}:{type(controller).__qualname__}",
            "params": json.dumps(p.describe()),
        },
    }
    gait = gait_of(controller)
    if gait is not None:  # the climbing gait: its parameters, roles; no d_move schedule
        out["gait"] = {
            "class": f"{type(controller).__module__}:{type(controller).__qualname__}",
            "params": json.dumps(gait.gait.describe()),
            "roles": json.dumps(list(gait.roles)),
        }
        out["run"]["d_move_m"] = "[]"
    return out


def geometry_metadata(model: RobotModel) -> dict[str, str]:
    """Every geometry value as text (SI units; sources in the attached file)."""
    out: dict[str, str] = {}
    for f in fields(model):
        if f.name == "sources":
            continue
        value = getattr(model, f.name)
        if f.name == "ladder":
            for lf in fields(value):
                out[f"ladder.{lf.name}"] = repr(getattr(value, lf.name))
        else:
            out[f.name] = json.dumps(list(value)) if isinstance(value, tuple) else repr(value)
    return out


def geometry_file_bytes(path: str | None) -> bytes:
    """The geometry file used: ``path`` or the packaged default."""
    if path:
        return Path(path).read_bytes()
    return resources.files("asterisk_logs").joinpath("data/asterisk.toml").read_bytes()


@contextmanager
def stop_on_signals(
    finish: Callable[[str], None] | None = None, stall_s: float = STALL_S
) -> Iterator[Callable[[TickEvent], str | None]]:
    """An observer that stops the run at the next tick after SIGINT or SIGTERM.

    ``finish(reason)`` finishes the log from a watchdog thread when the run has not stopped
    ``stall_s`` after the signal (a stalled controller); the process then exits.
    """
    received: list[str] = []
    running = threading.Event()
    running.set()

    def watchdog(signum: int) -> None:
        if not running.is_set() or finish is None:
            return
        name = signal.Signals(signum).name
        reason = f"stopped by {name}; the controller did not return from its step in {stall_s} s"
        finish(reason)
        print(f"error: {reason}; the log was finished", file=sys.stderr, flush=True)
        os._exit(128 + signum)  # the main thread is stuck in the controller: end the process

    def handler(signum: int, frame: FrameType | None) -> None:
        if not received:
            timer = threading.Timer(stall_s, watchdog, (signum,))
            timer.daemon = True
            timer.start()
        received.append(signal.Signals(signum).name)

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}

    def observer(event: TickEvent) -> str | None:
        return f"stopped by {received[0]}" if received else None

    try:
        yield observer
    finally:
        running.clear()
        for s, h in old.items():
            signal.signal(s, h)


@dataclass(frozen=True)
class RecordResult:
    """A finished recording."""

    path: Path
    outcome: RunOutcome
    messages: int
    summary: dict[str, Any]


def record_sim(
    model: RobotModel,
    controller: Controller,
    controller_ref: str,
    scenario: Scenario,
    out: str | Path,
    *,
    realistic: bool = False,
    perturbation: Perturbation | None = None,
    geometry_path: str | None = None,
    flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
    progress: Observer | None = None,
) -> RecordResult:
    """Run ``scenario`` in simulation and write its log to ``out``; ``perturbation``: the
    drawn world of a seed (:mod:`sim.perturb`), kept in the ``sim`` metadata record."""
    from sim.backend import SimBackend  # noqa: PLC0415 (MuJoCo only when simulating)
    from sim.experiment import SETTLE_S, FallDetector, settle_hanging  # noqa: PLC0415
    from sim.mjcf import scene_for  # noqa: PLC0415
    from sim.servo import ServoModel  # noqa: PLC0415

    servo = ServoModel(model.stall_torque_nm, realistic=realistic)
    backend = SimBackend(scene_for(model, servo, scenario.rungs, perturbation))
    fall = FallDetector(backend, settle_hanging(backend, SETTLE_S))
    with LogWriter(out, topics=schema.SIM_TOPICS, flush_interval_s=flush_interval_s) as writer:
        for name, data in run_metadata("sim", scenario, controller, controller_ref, 0).items():
            writer.add_metadata(name, data)
        run_info = {"servo": "realistic" if realistic else "ideal", "settle_s": str(SETTLE_S)}
        if perturbation is not None:
            run_info["seed"] = str(perturbation.seed)
            run_info["perturbation"] = perturbation.to_json()
        writer.add_metadata("sim", run_info)
        writer.add_metadata("robot_geometry", geometry_metadata(model))
        writer.add_attachment(
            "geometry.toml", "application/toml", geometry_file_bytes(geometry_path), 0
        )
        writer.add_attachment("model.mjcf.xml", "application/xml", backend.mjcf.encode(), 0)
        log = LogObserver(
            writer, backend, model, scenario, truth=lambda: fall.last_truth, controller=controller
        )
        log.note(0, INFO, f"start: {scenario.name} with {controller_ref} (sim)")
        writer.flush()

        def watch(event: TickEvent) -> str | None:
            reason = fall(event)  # ground truth of the tick, then the fall check
            log(event)  # the tick is logged even when it is the one that fell
            return reason

        observers: list[Observer] = [watch]
        if progress is not None:
            observers.append(progress)

        def finish_stalled(reason: str) -> None:
            t = log.last_t_ns
            writer.write_last("/events", t, event_payload(t, ERROR, f"end: {reason}"), STALL_S)
            writer.close(timeout_s=STALL_S)

        with stop_on_signals(finish_stalled) as stop:
            outcome = run(backend, controller, scenario, [*observers, stop])
        last_t = (outcome.ticks - 1) * scenario.period_ns
        reason = outcome.stop_reason or "finished"
        log.note(last_t, ERROR if reason.startswith("fell") else INFO, f"end: {reason}")
        truth = fall.last_truth
        summary: dict[str, Any] = {
            "ticks": outcome.ticks,
            "stop_reason": outcome.stop_reason,
            "rise_m": None if truth is None else float(truth.body_pos[2]) - fall.z0,
            "messages": writer.messages,
            "fell": reason.startswith("fell"),
        }
        gait = gait_of(controller)
        if gait is not None:  # a climb: how far it got, and why it stopped
            summary["rungs_climbed"] = int(gait.rungs_climbed)
            summary["gait_stop"] = gait.stop_reason
        if perturbation is not None:
            summary["perturbation"] = perturbation.to_dict()
        messages = writer.messages
    return RecordResult(Path(out), outcome, messages, summary)
