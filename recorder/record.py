"""Record an experiment: the control loop with a log observer writing every channel.

:func:`record_run` runs a scenario on any backend (its :class:`BackendRecording`, looked up by
name in :mod:`recorder.backends`) and writes the MCAP log of :mod:`asterisk_logs.log.schema`
(:func:`recorder.simulated.record_sim` on the simulated robot). SIGINT and SIGTERM stop the run
between two ticks and finish the file cleanly (summary, index); a controller stalled in a step
does not reach the next tick, so :data:`STALL_S` after the signal a watchdog thread finishes
the file itself and ends the process (exit 128 + the signal). The timed flushes bound what a
SIGKILL can lose.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, TypedDict

from asterisk_logs import __version__
from asterisk_logs.backend import Backend
from asterisk_logs.controllers.base import Controller, controller_record
from asterisk_logs.controllers.capabilities import gait_of
from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import kinematics
from asterisk_logs.log import schema
from asterisk_logs.log.channels import TickChannel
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
from asterisk_logs.run import RUN_SPEC_RECORD, RunSpec
from asterisk_logs.scenarios import Scenario
from recorder.signals import STALL_S, stop_on_signals

if TYPE_CHECKING:
    pass

__all__ = [
    "BackendRecording",
    "BaseRecording",
    "LogObserver",
    "RecordOptions",
    "RecordResult",
    "record_run",
    "run_metadata",
]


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
        channels: Sequence[TickChannel] = (),
    ) -> None:
        self.writer = writer
        #: Declared channels written after the format's own (:mod:`asterisk_logs.log.channels`).
        self.channels = tuple(channels)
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
        for channel in self.channels:
            payload = channel.encode(event)
            if payload is not None:
                w.write(channel.topic, t, payload)
        w.tick_done()
        return None


def run_metadata(
    backend: str, scenario: Scenario, controller: Controller, ref: str, seed: int
) -> dict[str, dict[str, str]]:
    """The metadata records of a run (schema, run, controller)."""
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
        "controller": controller_record(controller, ref),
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


@dataclass(frozen=True)
class RecordResult:
    """A finished recording."""

    path: Path
    outcome: RunOutcome
    messages: int
    summary: dict[str, Any]


class BackendRecording(Protocol):
    """One backend's part of a recording (:mod:`recorder.backends` looks them up by name).

    The recording path (:func:`record_run`) is the same for every backend; what differs is here:
    the backend driven, the channels it has, its metadata records and attachments, the checks
    before and after each tick is logged, the time of the end note, what happens after a fault
    and the summary. :class:`BaseRecording` has a default for each.
    """

    @property
    def name(self) -> str:
        """The backend's name in the logs' ``run.backend``."""
        ...

    @property
    def topics(self) -> tuple[str, ...]:
        """Topics the log declares (:mod:`asterisk_logs.log.schema`)."""
        ...

    @property
    def backend(self) -> Backend:
        """The robot the loop drives."""
        ...

    @property
    def truth(self) -> Callable[[], Any] | None:
        """Ground truth of the tick for /sim/contact_forces, or None (hardware)."""
        ...

    def metadata(self) -> dict[str, dict[str, str]]:
        """The backend's own metadata records."""
        ...

    def attachments(self) -> list[tuple[str, str, bytes]]:
        """(name, media type, data) attached besides geometry.toml."""
        ...

    def before_log(self, event: TickEvent) -> str | None:
        """Called before the tick is logged; a reason ends the run (the tick is logged)."""
        ...

    def after_log(self, event: TickEvent, writer: LogWriter) -> str | None:
        """Called after the tick is logged (write backend channels); a reason ends the run."""
        ...

    def end_time_ns(self, outcome: RunOutcome, scenario: Scenario) -> int:
        """Log time of the end note."""
        ...

    def is_fault(self, reason: str) -> bool:
        """Whether a stop reason is a fault (its end note is an ERROR)."""
        ...

    def after_run(self, reason: str) -> None:
        """What the robot does once the loop has stopped (hold after a fault)."""
        ...

    def summary(self, outcome: RunOutcome, messages: int, controller: Controller) -> dict[str, Any]:
        """The recording's summary (``asterisk record --json``)."""
        ...

    def close(self) -> None:
        """Release the backend."""
        ...


class BaseRecording:
    """Defaults of every :class:`BackendRecording` hook: a subclass sets ``name`` and
    ``backend`` and overrides what its backend does differently."""

    name = "robot"
    #: The channels every backend has (no truth, no bus statistics).
    topics: tuple[str, ...] = tuple(
        t for t in schema.TOPICS if t not in ("/sim/contact_forces", "/bus/stats")
    )
    truth: Callable[[], Any] | None = None
    backend: Backend

    def metadata(self) -> dict[str, dict[str, str]]:
        """No records of its own."""
        return {}

    def attachments(self) -> list[tuple[str, str, bytes]]:
        """No attachments of its own."""
        return []

    def before_log(self, event: TickEvent) -> str | None:
        """Nothing before the tick is logged."""
        return None

    def after_log(self, event: TickEvent, writer: LogWriter) -> str | None:
        """Nothing after the tick is logged."""
        return None

    def end_time_ns(self, outcome: RunOutcome, scenario: Scenario) -> int:
        """The last tick's time on the scenario's clock."""
        return (outcome.ticks - 1) * scenario.period_ns

    def is_fault(self, reason: str) -> bool:
        """No stop reason is a fault."""
        return False

    def after_run(self, reason: str) -> None:
        """Nothing once the loop stopped."""

    def summary(self, outcome: RunOutcome, messages: int, controller: Controller) -> dict[str, Any]:
        """Ticks and stop reason."""
        return {"ticks": outcome.ticks, "stop_reason": outcome.stop_reason}

    def close(self) -> None:
        """Close the backend."""
        self.backend.close()


def record_run(  # noqa: PLR0917 (what a recording is made of)
    recording: BackendRecording,
    model: RobotModel,
    controller: Controller,
    controller_ref: str,
    scenario: Scenario,
    out: str | Path,
    *,
    geometry_path: str | None = None,
    flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
    progress: Observer | None = None,
    spec: RunSpec | None = None,
    channels: Sequence[TickChannel] = (),
) -> RecordResult:
    """Run ``scenario`` on ``recording``'s backend and write its log to ``out`` (module
    docstring); ``spec``: the run's description, kept in the ``run_spec`` metadata record;
    ``channels``: channels declared besides the format's own, written every tick."""
    try:
        with LogWriter(out, topics=recording.topics, flush_interval_s=flush_interval_s) as writer:
            records = run_metadata(recording.name, scenario, controller, controller_ref, 0)
            for name, data in (records | recording.metadata()).items():
                writer.add_metadata(name, data)
            writer.add_metadata("robot_geometry", geometry_metadata(model))
            writer.add_attachment(
                "geometry.toml", "application/toml", geometry_file_bytes(geometry_path), 0
            )
            for name, media_type, blob in recording.attachments():
                writer.add_attachment(name, media_type, blob, 0)
            if spec is not None:
                writer.add_metadata(RUN_SPEC_RECORD, spec.metadata())
            for channel in channels:
                writer.add_channel(channel.topic, channel.schema_name, channel.msgdef.encode())
            log = LogObserver(
                writer, recording.backend, model, scenario, recording.truth, controller, channels
            )
            log.note(0, INFO, f"start: {scenario.name} with {controller_ref} ({recording.name})")
            writer.flush()

            def watch(event: TickEvent) -> str | None:
                reason = recording.before_log(event)
                log(event)  # the tick is logged even when it is the one that ends the run
                after = recording.after_log(event, writer)
                return reason if reason is not None else after

            observers: list[Observer] = [watch, *([progress] if progress is not None else [])]

            def finish_stalled(reason: str) -> None:
                # A hardware backend's servos keep their last goals (the stalled main thread
                # may own the bus): the robot holds where it is.
                t = log.last_t_ns
                writer.write_last("/events", t, event_payload(t, ERROR, f"end: {reason}"), STALL_S)
                writer.close(timeout_s=STALL_S)

            with stop_on_signals(finish_stalled) as stop:
                outcome = run(recording.backend, controller, scenario, [*observers, stop])
            reason = outcome.stop_reason or "finished"
            level = ERROR if recording.is_fault(reason) else INFO
            log.note(recording.end_time_ns(outcome, scenario), level, f"end: {reason}")
            recording.after_run(reason)
            messages = writer.messages
    finally:
        recording.close()
    return RecordResult(
        Path(out), outcome, messages, recording.summary(outcome, messages, controller)
    )


class RecordOptions(TypedDict, total=False):
    """The keyword options of :func:`record_run` that every backend's recording takes."""

    geometry_path: str | None
    flush_interval_s: float
    progress: Observer | None
    spec: RunSpec | None
    channels: Sequence[TickChannel]
