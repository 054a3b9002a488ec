"""Record an experiment on the real robot (or the bus emulator): ``asterisk record --backend
dynamixel``. The same log as in simulation, without ground truth, plus ``/bus/stats``.

Safety: after ``max_failures`` consecutive failed reads of a servo, or an overload or overheat
error bit, the run stops (the fault goes to /events); the last commands are held for
``hold_s``, then torque goes off as configured, and the log is finished cleanly. SIGINT and
SIGTERM do the same.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from asterisk_logs.controllers.base import Controller
from asterisk_logs.dynamixel import table as dt
from asterisk_logs.dynamixel.backend import DynamixelBackend, DynamixelConfig
from asterisk_logs.geometry import RobotModel
from asterisk_logs.log import schema
from asterisk_logs.log.encode import ERROR, INFO, event_payload, stamp
from asterisk_logs.log.writer import DEFAULT_FLUSH_INTERVAL_S, LogWriter
from asterisk_logs.loop import Observer, TickEvent, run
from asterisk_logs.scenarios import Scenario
from recorder.record import (
    STALL_S,
    LogObserver,
    RecordResult,
    geometry_file_bytes,
    geometry_metadata,
    run_metadata,
    stop_on_signals,
)

__all__ = ["SafetyMonitor", "record_dynamixel"]

#: Error bits that stop the robot: overload, overheating.
FATAL_BITS = dt.ERR_OVERLOAD | dt.ERR_OVERHEAT


class SafetyMonitor:
    """Observer: the reason to stop, or None (module docstring)."""

    def __init__(self, backend: DynamixelBackend, max_failures: int = 5) -> None:
        self.backend = backend
        self.max_failures = max_failures

    def __call__(self, event: TickEvent) -> str | None:
        b = self.backend
        ids = b.config.ids
        dead = np.flatnonzero(b.failures >= self.max_failures)
        if dead.size:
            return f"safe stop: servo {ids[int(dead[0])]} did not answer {self.max_failures} times"
        bad = np.flatnonzero(b.error_bits & FATAL_BITS)
        if bad.size:
            bits = int(b.error_bits[int(bad[0])])
            what = "overload" if bits & dt.ERR_OVERLOAD else "overheating"
            return f"safe stop: servo {ids[int(bad[0])]} reports {what} (error bits {bits:#04x})"
        return None


def _bus_stats(backend: DynamixelBackend, t_ns: int) -> bytes:
    sec, nsec = stamp(t_ns)
    return schema.BUS_STATS.encode(
        sec,
        nsec,
        backend.latency_us,
        backend.timeouts.astype(np.uint32),
        backend.corrupt.astype(np.uint32),
        backend.error_bits.astype(np.uint32),
        backend.cycle_period_s,
        backend.overruns,
    )


def record_dynamixel(  # noqa: PLR0917 (the recording's settings)
    model: RobotModel,
    controller: Controller,
    controller_ref: str,
    scenario: Scenario,
    config: DynamixelConfig,
    out: str | Path,
    *,
    geometry_path: str | None = None,
    flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
    max_failures: int = 5,
    hold_s: float = 0.5,
    progress: Observer | None = None,
) -> RecordResult:
    """Run ``scenario`` on the Dynamixel bus at ``config.port`` and write its log."""
    backend = DynamixelBackend(config, model)
    safety = SafetyMonitor(backend, max_failures)
    try:
        with LogWriter(out, topics=schema.HARDWARE_TOPICS, flush_interval_s=flush_interval_s) as w:
            for name, data in run_metadata(
                "dynamixel", scenario, controller, controller_ref, 0
            ).items():
                w.add_metadata(name, data)
            w.add_metadata(
                "dynamixel",
                {
                    "port": config.port,
                    "baud": str(config.baud),
                    "ids": ",".join(map(str, config.ids)),
                    "return_delay": str(config.return_delay),
                    "start_monotonic_ns": str(time.monotonic_ns()),
                },
            )
            w.add_metadata("robot_geometry", geometry_metadata(model))
            w.add_attachment(
                "geometry.toml", "application/toml", geometry_file_bytes(geometry_path), 0
            )
            log = LogObserver(w, backend, model, scenario, controller=controller)
            log.note(0, INFO, f"start: {scenario.name} with {controller_ref} (dynamixel)")
            w.flush()

            def watch(event: TickEvent) -> str | None:
                log(event)
                w.write("/bus/stats", event.reading.t_ns, _bus_stats(backend, event.reading.t_ns))
                return safety(event)

            observers: list[Observer] = [watch, *([progress] if progress else [])]

            def finish_stalled(reason: str) -> None:
                # The servos keep their last goals (torque on, whatever torque_off_on_close
                # says: the stalled main thread may own the bus): the robot holds where it is.
                t = log.last_t_ns
                w.write_last("/events", t, event_payload(t, ERROR, f"end: {reason}"), STALL_S)
                w.close(timeout_s=STALL_S)

            with stop_on_signals(finish_stalled) as stop:
                outcome = run(backend, controller, scenario, [*observers, stop])
            reason = outcome.stop_reason or "finished"
            t_end = time.monotonic_ns() - backend._t0
            log.note(t_end, ERROR if reason.startswith("safe stop") else INFO, f"end: {reason}")
            if reason.startswith("safe stop"):
                deadline = time.monotonic() + hold_s
                while time.monotonic() < deadline:  # hold the last commands
                    backend.write(backend.last_sent)
                    backend.wait_period()
            messages = w.messages
    finally:
        backend.close()
    summary = {"ticks": outcome.ticks, "stop_reason": outcome.stop_reason, "rise_m": None}
    return RecordResult(Path(out), outcome, messages, summary)
