"""A Dynamixel Protocol 1.0 bus of DX-117 servos on a pseudo-terminal, for the real dynamixel-sdk.

The emulator opens a pty and answers on its master side: PING, READ, WRITE, REG_WRITE, ACTION,
RESET and SYNC_WRITE, on a DX-117 control table per servo (:mod:`asterisk_logs.dynamixel.table`).
Replies take the wire time a real bus would (status bytes x 10 bits at the servos' baud rate,
plus their return delay); the emulator sleeps for it, never spins.

Servos: *ideal* ones move towards their goal at the DX-117's no-load speed once torque is
enabled; or, given a ``model`` callback, each write and read goes through it (software in the
loop, :mod:`sim.sil`).

Faults, each with its probability per reply: ``drop`` (no reply), ``corrupt`` (bad checksum),
``late`` (the reply comes after the SDK has given up: it is then taken as the answer to the next
request, as the SDK does on a real bus), ``wrong_id`` (another servo's id), ``error`` (overload
bit set).
"""

from __future__ import annotations

import os
import random
import select
import threading
import time
import tty
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from asterisk_logs.dynamixel import table as dt
from asterisk_logs.errors import ParameterError

__all__ = ["BusEmulator", "Faults", "checksum", "parse_faults"]

PING, READ, WRITE, REG_WRITE, ACTION, RESET, SYNC_WRITE = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x83
BROADCAST = 0xFE
#: DX-117 no-load speed, about 85 rpm [counts/s].
NO_LOAD_SPEED = 85 / 60 * 300 / 360 * 1023 * 360 / 300
#: How late a "late" reply comes [s]: after the SDK's timeout (about 34 ms by default).
LATE_S = 0.040


def checksum(body: bytes) -> int:
    """Protocol 1.0 checksum of ID, LENGTH, INSTRUCTION/ERROR and the parameters."""
    return (~sum(body)) & 0xFF


@dataclass
class Faults:
    """Fault probabilities per reply (module docstring)."""

    drop: float = 0.0
    corrupt: float = 0.0
    late: float = 0.0
    wrong_id: float = 0.0
    error: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("drop", "corrupt", "late", "wrong_id", "error"):
            p = getattr(self, name)
            if not 0.0 <= p <= 1.0:
                raise ParameterError(f"fault {name} = {p}", "give a probability in 0..1")


def parse_faults(text: str) -> Faults:
    """``drop=0.01,corrupt=0.005`` -> Faults."""
    values: dict[str, float] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        name, sep, value = item.partition("=")
        if not sep or name not in ("drop", "corrupt", "late", "wrong_id", "error", "seed"):
            raise ParameterError(
                f"fault {item!r}", "write NAME=P with NAME drop, corrupt, late, wrong_id or error"
            )
        try:
            values[name] = float(value)
        except ValueError as err:
            raise ParameterError(f"fault {item!r} is not a number", "write e.g. drop=0.01") from err
    seed = int(values.pop("seed", 0))
    return Faults(**values, seed=seed)


@dataclass
class _Servo:
    table: bytearray
    registered: tuple[int, bytes] | None = None
    position: float = float(dt.CENTRE)  # continuous, counts
    last: float = field(default_factory=time.monotonic)
    #: How the servo is mounted: its count at joint angle 0, and +1 if the count grows with
    #: the angle (what ``asterisk bus calibrate`` has to find).
    zero: int = dt.CENTRE
    sign: int = 1

    def advance(self, now: float) -> None:
        """Ideal servo: move towards the goal at the no-load speed while torque is on."""
        dt_s = now - self.last
        self.last = now
        if not dt.get(self.table, "torque_enable"):
            return
        goal = dt.get(self.table, "goal_position")
        step = NO_LOAD_SPEED * dt_s
        self.position += max(-step, min(step, goal - self.position))
        dt.put(self.table, "present_position", round(self.position))
        dt.put(self.table, "moving", int(abs(goal - self.position) > 0.5))


class BusEmulator:
    """The emulated bus (module docstring). ``start()`` opens the pty; ``path`` is its name."""

    def __init__(
        self,
        ids: Sequence[int] = tuple(range(1, 19)),
        baud: int = 1_000_000,
        faults: Faults | None = None,
        model: Callable[[BusEmulator], None] | None = None,
        return_delay: int | None = None,
        *,
        zeros: Mapping[int, int] | None = None,
        signs: Mapping[int, int] | None = None,
    ) -> None:
        value = dt.baud_register(baud)
        if return_delay is not None:
            dt.check_return_delay(return_delay)
        zeros, signs = zeros or {}, signs or {}
        if any(v not in (-1, 1) for v in signs.values()):
            raise ParameterError(f"signs {dict(signs)}", "give +1 or -1 per servo id")
        self.servos = {
            i: _Servo(dt.defaults(i), zero=zeros.get(i, dt.CENTRE), sign=signs.get(i, 1))
            for i in ids
        }
        for s in self.servos.values():
            s.position = float(s.zero)  # powered on with every joint at 0 rad
            dt.put(s.table, "present_position", s.zero)
            dt.put(s.table, "goal_position", s.zero)
            dt.put(s.table, "baud_rate", value)
            if return_delay is not None:
                dt.put(s.table, "return_delay_time", return_delay)
        self.faults = faults or Faults()
        self._rng = random.Random(self.faults.seed)
        self.model = model
        self.stats = {"requests": 0, "replies": 0, "dropped": 0, "corrupted": 0, "late": 0}
        self._master = -1
        self._slave = -1
        self.path = ""
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._lock = threading.Lock()

    # ------------------------------------------------------------ the mounting
    def to_counts(self, servo_id: int, angle_rad: float) -> int:
        """The count servo ``servo_id`` reads at joint angle ``angle_rad`` (its zero and sign)."""
        s = self.servos[servo_id]
        return dt.to_counts(angle_rad, s.sign, s.zero)

    def from_counts(self, servo_id: int, count: int) -> float:
        """The joint angle [rad] of servo ``servo_id`` at ``count``."""
        s = self.servos[servo_id]
        return dt.from_counts(count, s.sign, s.zero)

    def move_by_hand(self, servo_id: int, angle_rad: float) -> None:
        """A person turns a limp joint to ``angle_rad`` (joint convention, kinematics.py)."""
        s = self.servos[servo_id]
        with self._lock:
            s.position = float(self.to_counts(servo_id, angle_rad))
            dt.put(s.table, "present_position", round(s.position))
            if not dt.get(s.table, "torque_enable"):
                dt.put(s.table, "goal_position", round(s.position))

    # ------------------------------------------------------------ life cycle
    def start(self) -> BusEmulator:
        """Open the pty (slave in raw mode, kept open) and serve in a thread."""
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.path = os.ttyname(self._slave)
        self._thread = threading.Thread(target=self._serve, name="dxl-emulator", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop serving and close the pty."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2)
        for fd in (self._master, self._slave):
            if fd >= 0:
                os.close(fd)
        self._master = self._slave = -1

    def __enter__(self) -> BusEmulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------ serving
    def _serve(self) -> None:
        buf = bytearray()
        while not self._stop.is_set():
            ready, _, _ = select.select([self._master], [], [], 0.05)
            if not ready:
                continue
            try:
                buf += os.read(self._master, 4096)
            except OSError:
                return
            while True:
                packet = _take_packet(buf)
                if packet is None:
                    break
                self._handle(packet)

    def wire_time(self, n_bytes: int, servo_id: int) -> float:
        """Seconds a reply of ``n_bytes`` takes on the bus from ``servo_id``: return delay (2 µs
        per count) + 10 bits per byte at the servo's baud rate."""
        t = self.servos[servo_id].table
        baud = 2_000_000 / (dt.get(t, "baud_rate") + 1)
        return dt.get(t, "return_delay_time") * 2e-6 + n_bytes * 10 / baud

    def _reply(self, servo_id: int, error: int, params: bytes = b"") -> None:
        f = self.faults
        rng = self._rng
        self.stats["replies"] += 1
        if rng.random() < f.drop:
            self.stats["dropped"] += 1
            return
        reply_id = servo_id
        if rng.random() < f.wrong_id:
            reply_id = (servo_id % 253) + 1
        if rng.random() < f.error:
            error |= dt.ERR_OVERLOAD
        body = bytes([reply_id, len(params) + 2, error]) + params
        packet = b"\xff\xff" + body + bytes([checksum(body)])
        if rng.random() < f.corrupt:
            self.stats["corrupted"] += 1
            packet = packet[:-1] + bytes([packet[-1] ^ 0x5A])
        delay = self.wire_time(len(packet), servo_id)
        if rng.random() < f.late:
            self.stats["late"] += 1
            delay += LATE_S
        time.sleep(delay)
        os.write(self._master, packet)

    def _handle(self, packet: bytes) -> None:
        servo_id, instruction, params = packet[2], packet[4], packet[5:-1]
        self.stats["requests"] += 1
        if checksum(packet[2:-1]) != packet[-1]:
            if servo_id in self.servos:
                self._reply(servo_id, dt.ERR_CHECKSUM)
            return
        with self._lock:
            now = time.monotonic()
            if instruction == SYNC_WRITE:
                self._sync_write(params, now)
                return
            if servo_id == BROADCAST:
                for s in self.servos.values():
                    self._apply(s, instruction, params, now)
                return
            servo = self.servos.get(servo_id)
            if servo is None:
                return  # nobody answers for an absent id
            reply = self._apply(servo, instruction, params, now)
        if reply is not None:
            self._reply(servo_id, *reply)

    def _apply(
        self, s: _Servo, instruction: int, params: bytes, now: float
    ) -> tuple[int, bytes] | None:
        """Execute one instruction on a servo; return (error, reply params) or None."""
        if self.model is None:
            s.advance(now)
        if instruction == PING:
            return 0, b""
        if instruction == READ and len(params) == 2:
            addr, n = params
            if self.model is not None:
                self.model(self)
            if addr + n > dt.TABLE_SIZE:
                return dt.ERR_RANGE, b""
            return 0, bytes(s.table[addr : addr + n])
        if instruction in (WRITE, REG_WRITE) and len(params) >= 2:
            addr, data = params[0], bytes(params[1:])
            if addr + len(data) > dt.TABLE_SIZE or addr < 3:
                return dt.ERR_RANGE, b""
            if instruction == REG_WRITE:
                s.registered = (addr, data)
                dt.put(s.table, "registered", 1)
            else:
                self._write(s, addr, data)
            return 0, b""
        if instruction == ACTION:
            if s.registered is not None:
                self._write(s, *s.registered)
                s.registered = None
                dt.put(s.table, "registered", 0)
            return 0, b""
        if instruction == RESET:
            sid = dt.get(s.table, "id")
            s.table[:] = dt.defaults(sid)
            s.position = float(dt.CENTRE)
            return 0, b""
        return dt.ERR_INSTRUCTION, b""

    def _write(self, s: _Servo, addr: int, data: bytes) -> None:
        s.table[addr : addr + len(data)] = data
        if self.model is not None:
            self.model(self)

    def _sync_write(self, params: bytes, now: float) -> None:
        if len(params) < 2:
            return
        addr, n = params[0], params[1]
        body = params[2:]
        for k in range(0, len(body) - n, n + 1):
            s = self.servos.get(body[k])
            if s is not None:
                if self.model is None:
                    s.advance(now)
                s.table[addr : addr + n] = body[k + 1 : k + 1 + n]
        if self.model is not None:
            self.model(self)


def _take_packet(buf: bytearray) -> bytes | None:
    """Cut the next complete instruction packet from ``buf`` (dropping noise before it)."""
    while True:
        start = buf.find(b"\xff\xff")
        if start < 0:
            del buf[:-1]
            return None
        if start:
            del buf[:start]
        if len(buf) < 4:
            return None
        if buf[2] == 0xFF:  # a third 0xFF: the header started one byte later
            del buf[:1]
            continue
        total = buf[3] + 4
        if len(buf) < total:
            return None
        packet = bytes(buf[:total])
        del buf[:total]
        return packet
