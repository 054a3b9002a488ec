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
from typing import Any, Unpack

import numpy as np

from asterisk_logs.controllers.base import Controller
from asterisk_logs.dynamixel import table as dt
from asterisk_logs.dynamixel.backend import DynamixelBackend, DynamixelConfig
from asterisk_logs.geometry import RobotModel
from asterisk_logs.log import schema
from asterisk_logs.log.encode import stamp
from asterisk_logs.log.writer import LogWriter
from asterisk_logs.loop import RunOutcome, TickEvent
from asterisk_logs.scenarios import Scenario
from recorder.record import BaseRecording, RecordOptions, RecordResult, record_run

__all__ = ["DynamixelRecording", "SafetyMonitor", "record_dynamixel"]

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


class DynamixelRecording(BaseRecording):
    """A recording on the Dynamixel bus: /bus/stats every tick, the safety monitor, the
    ``dynamixel`` metadata record; after a safe stop the last commands are held for
    ``hold_s`` before the backend closes."""

    name = "dynamixel"
    topics = schema.HARDWARE_TOPICS

    def __init__(
        self,
        config: DynamixelConfig,
        model: RobotModel,
        max_failures: int = 5,
        hold_s: float = 0.5,
    ) -> None:
        self.config = config
        self.hold_s = hold_s
        self.backend = self.bus = DynamixelBackend(config, model)
        self.safety = SafetyMonitor(self.bus, max_failures)

    def metadata(self) -> dict[str, dict[str, str]]:
        """The ``dynamixel`` record: port, baud, ids, return delay, the clock's start."""
        c = self.config
        return {
            "dynamixel": {
                "port": c.port,
                "baud": str(c.baud),
                "ids": ",".join(map(str, c.ids)),
                "return_delay": str(c.return_delay),
                "start_monotonic_ns": str(time.monotonic_ns()),
            }
        }

    def after_log(self, event: TickEvent, writer: LogWriter) -> str | None:
        """The bus statistics of the tick, then the safety check."""
        t_ns = event.reading.t_ns
        writer.write("/bus/stats", t_ns, _bus_stats(self.bus, t_ns))
        return self.safety(event)

    def end_time_ns(self, outcome: RunOutcome, scenario: Scenario) -> int:
        """Now, on the backend's clock."""
        return self.bus.now_ns()

    def is_fault(self, reason: str) -> bool:
        """A safe stop."""
        return reason.startswith("safe stop")

    def after_run(self, reason: str) -> None:
        """After a safe stop, hold the last commands for ``hold_s``."""
        if not self.is_fault(reason):
            return
        b = self.bus
        deadline = time.monotonic() + self.hold_s
        while time.monotonic() < deadline:
            b.write(b.last_sent)
            b.wait_period()

    def summary(self, outcome: RunOutcome, messages: int, controller: Controller) -> dict[str, Any]:
        """Ticks and stop reason (no truth: the rise is unknown)."""
        return {"ticks": outcome.ticks, "stop_reason": outcome.stop_reason, "rise_m": None}

    def close(self) -> None:
        """Hold or release the servos as configured, free the port."""
        self.bus.close()


def record_dynamixel(  # noqa: PLR0917 (the recording's settings)
    model: RobotModel,
    controller: Controller,
    controller_ref: str,
    scenario: Scenario,
    config: DynamixelConfig,
    out: str | Path,
    *,
    max_failures: int = 5,
    hold_s: float = 0.5,
    **options: Unpack[RecordOptions],
) -> RecordResult:
    """Run ``scenario`` on the Dynamixel bus at ``config.port`` and write its log."""
    recording = DynamixelRecording(config, model, max_failures, hold_s)
    return record_run(recording, model, controller, controller_ref, scenario, out, **options)
