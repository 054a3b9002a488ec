"""The Dynamixel DX-117 backend: the real robot behind :class:`asterisk_logs.backend.Backend`.

dynamixel-sdk's PortHandler with the Protocol 1.0 PacketHandler. Each cycle: one SYNC_WRITE of
the 18 goal positions, then 18 unicast READs of the present positions (Protocol 1.0 has no sync
read). Servo ids: leg i joint j -> 3·i + j (1..18) unless configured; per joint a direction sign
and a zero count (calibration; uncalibrated: count 512 = 0 rad, sign +1).

Safety: goals are clamped to the joint limits and to a maximum change per cycle. A failed read
is marked stale (``Reading.fresh``) and its last good value kept. The SDK clears its input before
each request, but a reply that comes after the next request went out is taken as that request's
answer (dynamixel-sdk 4.1.0, measured on a pty; tests/asterisk_logs/test_emulator.py): so the
read of a servo after its failed read is marked stale too. ``failures`` counts consecutive
failures per servo.
"""

from __future__ import annotations

import select
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import dynamixel_sdk as sdk
import numpy as np

from asterisk_logs.backend import CONTROL_PERIOD_NS, Compliance, Reading
from asterisk_logs.dynamixel import table as dt
from asterisk_logs.errors import AsteriskError
from asterisk_logs.geometry import N_JOINTS, N_LEGS, RobotModel
from asterisk_logs.kinematics import FloatArray

__all__ = ["BusError", "DynamixelBackend", "DynamixelConfig", "load_config"]

_N = N_LEGS * N_JOINTS
#: Attempts of a set-up ping or write before the backend gives up.
RETRIES = 3


class BusError(AsteriskError):
    """The servo bus cannot be used (port, missing or wrong servos)."""


def load_config(path: str | Path, port: str | None = None) -> DynamixelConfig:
    """A :class:`DynamixelConfig` from a TOML file (``[bus]`` port, baud, return_delay;
    ``[servos]`` ids, signs, zeros (18 each, leg-major); ``[compliance]`` margin, slope, punch;
    ``[safety]`` max_step_rad, torque_off_on_close). ``port`` overrides the file's."""
    p = Path(path)
    try:
        doc = tomllib.loads(p.read_text("utf-8"))
    except OSError as err:
        raise BusError(f"cannot read {p}: {err.strerror}", "check the path") from err
    except tomllib.TOMLDecodeError as err:
        raise BusError(f"{p} is not valid TOML ({err})", "fix the syntax") from err
    bus, servos = doc.get("bus", {}), doc.get("servos", {})
    comp, safety = doc.get("compliance", {}), doc.get("safety", {})
    kwargs: dict[str, Any] = {}
    try:
        kwargs["port"] = port or str(bus["port"])
    except KeyError as err:
        raise BusError(f"{p}: [bus] port is missing", 'add port = "/dev/ttyUSB0"') from err
    for key in ("baud", "return_delay"):
        if key in bus:
            kwargs[key] = int(bus[key])
    for key in ("ids", "signs", "zeros"):
        if key in servos:
            values = tuple(int(v) for v in servos[key])
            if len(values) != _N:
                raise BusError(f"{p}: [servos] {key} has {len(values)} values", "give 18")
            kwargs[key] = values
    if any(s not in (-1, 1) for s in kwargs.get("signs", ())):
        raise BusError(f"{p}: [servos] signs must be +1 or -1", "fix the signs")
    if comp:
        kwargs["compliance"] = Compliance(
            margin=int(comp.get("margin", 1)),
            slope=int(comp.get("slope", 32)),
            punch=int(comp.get("punch", 32)),
        )
    if "max_step_rad" in safety:
        kwargs["max_step_rad"] = float(safety["max_step_rad"])
    if "torque_off_on_close" in safety:
        kwargs["torque_off_on_close"] = bool(safety["torque_off_on_close"])
    return DynamixelConfig(**kwargs)


@dataclass(frozen=True)
class DynamixelConfig:
    """Port and servo settings (defaults: the DX-117 manual, docs/dynamixel.md)."""

    port: str
    baud: int = 1_000_000
    ids: tuple[int, ...] = tuple(3 * i + j for i in range(N_LEGS) for j in range(1, 4))
    signs: tuple[int, ...] = (1,) * _N
    zeros: tuple[int, ...] = (dt.CENTRE,) * _N
    compliance: Compliance = field(default_factory=Compliance)
    return_delay: int = 0  # x 2 µs
    max_step_rad: float = 0.05  # largest goal change per cycle
    torque_off_on_close: bool = True
    #: Limp: torque stays off and no goal is sent; the joints are read while a person moves
    #: them (checking a calibration, logging by hand).
    torque_off: bool = False

    def __post_init__(self) -> None:
        dt.baud_register(self.baud)
        dt.check_return_delay(self.return_delay)


#: Longest wait for reply bytes in one read of the port [s] (the SDK loops until its timeout).
_WAIT_S = 0.0005


class WaitingPortHandler(sdk.PortHandler):  # type: ignore[misc]
    """The SDK's PortHandler, waiting for reply bytes in select() instead of spinning.

    The SDK opens the port non-blocking and polls ``readPort`` in a loop until a reply is
    complete or times out: a core at 100 % for the whole cycle. On a shared 2-core host that
    starves whatever else runs (an emulator, the recorder's flushes) and shows as overruns of
    the 17.6 ms period. Waiting in select() returns as soon as a byte arrives, so a reply is
    read no later; where the port has no file descriptor it reads as the SDK does.
    """

    def readPort(self, length: int) -> Any:  # noqa: N802 (the SDK's name)
        data = self.ser.read(length)
        if data:
            return data
        try:
            select.select([self.ser.fileno()], [], [], _WAIT_S)
        except (AttributeError, OSError, ValueError):
            return data
        return self.ser.read(length)


class DynamixelBackend:
    """The robot on a Dynamixel bus (module docstring)."""

    def __init__(self, config: DynamixelConfig, model: RobotModel) -> None:
        self.config = config
        self.period_ns = CONTROL_PERIOD_NS
        self._lo = np.tile(np.asarray(model.joint_min_rad), N_LEGS)
        self._hi = np.tile(np.asarray(model.joint_max_rad), N_LEGS)
        self.port = WaitingPortHandler(config.port)
        self.packet = sdk.PacketHandler(1.0)
        try:
            opened = self.port.openPort()
        except (OSError, ValueError) as err:  # serial.SerialException is an OSError
            raise BusError(f"cannot open {config.port} ({err})", "check the port name") from err
        if not opened:
            raise BusError(f"cannot open {config.port}", "check the port name and permissions")
        if not self.port.setBaudRate(config.baud):
            raise BusError(f"cannot set {config.baud} bps on {config.port}", "check --baud")
        self.failures = np.zeros(_N, dtype=np.int64)
        #: Error bits seen per servo since connect (overload 0x20, overheat 0x04, ...).
        self.error_bits = np.zeros(_N, dtype=np.int64)
        #: Bus statistics: last read round trip [µs]; reads without reply; corrupt replies.
        self.latency_us = np.zeros(_N)
        self.timeouts = np.zeros(_N, dtype=np.int64)
        self.corrupt = np.zeros(_N, dtype=np.int64)
        #: Cycles longer than the period, and the last cycle's length [s].
        self.overruns = 0
        self.cycle_period_s = 0.0
        self._cycle_start = 0
        #: Slow channels, one servo per cycle in turn: load as torque [N·m] (from present load,
        #: ±1023 = the maximum torque), supply voltage [V], temperature [°C]; NaN until read.
        self.effort = np.full(_N, np.nan)
        self.voltage_v = np.full(_N, np.nan)
        self.temperature_c = np.full(_N, np.nan)
        self._slow = 0
        self._stall_nm = model.stall_torque_nm
        self._suspect = np.zeros(_N, dtype=bool)
        self._q = np.zeros(_N)
        self._goal: FloatArray | None = None
        self._t0 = time.monotonic_ns()
        self._next = self._t0
        self._check_servos()
        self.set_compliance(config.compliance)
        for sid in config.ids:
            self._write1(sid, "return_delay_time", config.return_delay)
            self._write1(sid, "torque_enable", 0 if config.torque_off else 1)

    # ------------------------------------------------------------ set-up
    def _check_servos(self) -> None:
        missing, wrong = [], []
        for sid in self.config.ids:
            for _ in range(RETRIES):
                model, result, _ = self.packet.ping(self.port, sid)
                if result == sdk.COMM_SUCCESS:
                    break
                self.port.clearPort()
            if result != sdk.COMM_SUCCESS:
                missing.append(sid)
            elif model != dt.DX117_MODEL:
                wrong.append(f"{sid} (model {model})")
        if missing or wrong:
            self.port.closePort()
            parts = []
            if missing:
                parts.append(f"no reply from ids {missing}")
            if wrong:
                parts.append(f"not DX-117: {', '.join(wrong)}")
            raise BusError(
                "; ".join(parts), "check power, wiring, ids and baud rate (one id per servo)"
            )

    def _write1(self, sid: int, name: str, value: int) -> None:
        addr, size = dt.REG[name]
        write = self.packet.write1ByteTxRx if size == 1 else self.packet.write2ByteTxRx
        for _ in range(RETRIES):
            result, _ = write(self.port, sid, addr, value)
            if result == sdk.COMM_SUCCESS:
                return
            self.port.clearPort()
        raise BusError(f"servo {sid}: writing {name} failed {RETRIES} times", "check the bus")

    def set_compliance(self, compliance: Compliance) -> None:
        """Compliance margins, slopes and punch of every servo."""
        for sid in self.config.ids:
            for name in ("cw_compliance_margin", "ccw_compliance_margin"):
                self._write1(sid, name, compliance.margin)
            for name in ("cw_compliance_slope", "ccw_compliance_slope"):
                self._write1(sid, name, compliance.slope)
            self._write1(sid, "punch", compliance.punch)

    # ------------------------------------------------------------ protocol
    def read(self) -> Reading:
        """Present positions of all joints; failed and possibly stale reads are not fresh."""
        c = self.config
        now = time.monotonic_ns()
        if self._cycle_start:
            self.cycle_period_s = (now - self._cycle_start) * 1e-9
            if now - self._cycle_start > self.period_ns * 1.02:
                self.overruns += 1
        self._cycle_start = now
        fresh = np.ones(_N, dtype=bool)
        addr = dt.REG["present_position"][0]
        for k, sid in enumerate(c.ids):
            t0 = time.perf_counter_ns()
            data, result, error = self.packet.readTxRx(self.port, sid, addr, 2)
            self.latency_us[k] = (time.perf_counter_ns() - t0) * 1e-3
            if result == sdk.COMM_SUCCESS and len(data) != 2:
                result = sdk.COMM_RX_CORRUPT  # an error status without data (the SDK then raises)
            if result == sdk.COMM_RX_TIMEOUT:
                self.timeouts[k] += 1
            elif result == sdk.COMM_RX_CORRUPT:
                self.corrupt[k] += 1
            value = data[0] | (data[1] << 8) if result == sdk.COMM_SUCCESS else 0
            self.error_bits[k] |= error if result == sdk.COMM_SUCCESS else 0
            if result != sdk.COMM_SUCCESS or self._suspect[k] or value > 1023:
                fresh[k] = False
                self._suspect[k] = result != sdk.COMM_SUCCESS
                self.failures[k] = self.failures[k] + 1 if result != sdk.COMM_SUCCESS else 0
                continue
            self.failures[k] = 0
            self._q[k] = dt.from_counts(value, c.signs[k], c.zeros[k])
        self._read_slow()
        shape = (N_LEGS, N_JOINTS)
        return Reading(
            t_ns=self.now_ns(),
            q=self._q.reshape(shape).copy(),
            dq=np.full(shape, np.nan),
            effort=self.effort.reshape(shape).copy(),
            fresh=fresh.reshape(shape),
        )

    def _read_slow(self) -> None:
        """Load, voltage and temperature of one servo (the next in turn): 2 short reads."""
        k = self._slow
        self._slow = (k + 1) % _N
        sid = self.config.ids[k]
        load, result, _ = self.packet.readTxRx(self.port, sid, dt.REG["present_load"][0], 4)
        if result == sdk.COMM_SUCCESS and len(load) == 4:
            raw = load[0] | (load[1] << 8)
            magnitude = (raw & 0x3FF) / 1023 * self._stall_nm
            self.effort[k] = -magnitude if raw & 0x400 else magnitude
            self.voltage_v[k] = load[2] / 10
            self.temperature_c[k] = load[3]

    def write(self, q_cmd: FloatArray) -> None:
        """SYNC_WRITE the goals, clamped to the joint limits and the maximum change per cycle
        (none with ``torque_off``)."""
        c = self.config
        goal = np.clip(np.asarray(q_cmd, dtype=np.float64).reshape(-1), self._lo, self._hi)
        if self._goal is not None:
            goal = np.clip(goal, self._goal - c.max_step_rad, self._goal + c.max_step_rad)
        self._goal = goal
        if c.torque_off:
            return  # limp: nothing is sent
        sync = sdk.GroupSyncWrite(self.port, self.packet, dt.REG["goal_position"][0], 2)
        for k, sid in enumerate(c.ids):
            count = dt.to_counts(float(goal[k]), c.signs[k], c.zeros[k])
            sync.addParam(sid, count.to_bytes(2, "little"))
        sync.txPacket()

    @property
    def last_sent(self) -> FloatArray:
        """The goals of the last write (after clamping)."""
        if self._goal is None:
            return self._q.reshape(N_LEGS, N_JOINTS).copy()
        return self._goal.reshape(N_LEGS, N_JOINTS).copy()

    def wait_period(self) -> None:
        """Sleep until the next 17.6 ms tick of the monotonic clock."""
        self._next += self.period_ns
        delay = (self._next - time.monotonic_ns()) * 1e-9
        if delay > 0:
            time.sleep(delay)
        else:
            self._next = time.monotonic_ns()  # overrun: start the next period now

    def now_ns(self) -> int:
        """Backend time [ns]: the monotonic clock since the backend opened the bus."""
        return time.monotonic_ns() - self._t0

    def close(self) -> None:
        """Torque off (if configured) and close the port."""
        if self.config.torque_off_on_close:
            for sid in self.config.ids:
                addr = dt.REG["torque_enable"][0]
                self.packet.write1ByteTxRx(self.port, sid, addr, 0)
        self.port.closePort()
