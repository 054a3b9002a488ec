"""The first hour on the robot: find the servos, capture each joint's zero and sign, check them.

* :func:`scan` pings every id and reads what each servo that answers reports (model, firmware,
  voltage, temperature, error bits): the robot needs 18 DX-117s at the ids of the bus config.
* :func:`calibrate` turns the torque off and asks a person to put the robot in the reference
  posture (:data:`REFERENCE_POSTURE`): each servo's count there is its zero. Then each joint is
  moved a little by hand in its positive direction (:func:`positive_move`); the sign of the
  count's change is the servo's sign. Both go to the bus config (:func:`config_toml`).
* :func:`check` reads every joint back through a config and compares it with the reference.

Joint conventions are those of :mod:`asterisk_logs.kinematics`: J1 turns a leg about the body's
x axis (the normal to the body plane, towards the ladder), positive from +z towards +y, i.e.
from leg i towards leg i + 1; J2 and J3 positive move the foot towards +x, the ladder side.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import dynamixel_sdk as sdk
import numpy as np

from asterisk_logs.dynamixel import table as dt
from asterisk_logs.dynamixel.backend import BusError, DynamixelConfig, WaitingPortHandler
from asterisk_logs.geometry import N_JOINTS, N_LEGS, RobotModel

__all__ = [
    "MIN_MOVE_COUNTS",
    "REFERENCE_POSTURE",
    "REFERENCE_TEXT",
    "ServoInfo",
    "calibrate",
    "check",
    "config_toml",
    "open_bus",
    "positive_move",
    "scan",
    "scan_report",
]

#: The reference posture [rad] (legs, J1-J3): every joint at 0 (kinematics.py).
REFERENCE_POSTURE = np.zeros((N_LEGS, N_JOINTS))
REFERENCE_TEXT = (
    "lay the robot flat on a table, ladder side (+x) up, and stretch every leg straight out "
    "from the body centre along its mount direction, in the body plane: J1, J2 and J3 all at 0 "
    "(the 880 mm span posture; joint conventions at the top of asterisk_logs/kinematics.py)"
)
#: A hand move shorter than this is not taken as a sign (10 counts = 2.9 deg).
MIN_MOVE_COUNTS = 10
#: Error bits of a status packet, by name (DX-117 e-manual).
ERROR_NAMES = {
    dt.ERR_VOLTAGE: "input voltage",
    dt.ERR_ANGLE: "angle limit",
    dt.ERR_OVERHEAT: "overheating",
    dt.ERR_RANGE: "range",
    dt.ERR_CHECKSUM: "checksum",
    dt.ERR_OVERLOAD: "overload",
    dt.ERR_INSTRUCTION: "instruction",
}


@dataclass(frozen=True)
class ServoInfo:
    """What a servo that answered a ping reports."""

    id: int
    model: int
    firmware: int
    voltage_v: float
    temperature_c: int
    error: int

    @property
    def errors(self) -> list[str]:
        """The names of the error bits set."""
        return [name for bit, name in ERROR_NAMES.items() if self.error & bit]


def open_bus(port: str, baud: int) -> tuple[Any, Any]:
    """(port handler, packet handler) of a Protocol 1.0 bus; :class:`BusError` if it fails."""
    dt.baud_register(baud)
    handler = WaitingPortHandler(port)
    try:
        opened = handler.openPort()
    except (OSError, ValueError) as err:
        raise BusError(f"cannot open {port} ({err})", "check the port name") from err
    if not opened:
        raise BusError(f"cannot open {port}", "check the port name and permissions")
    if not handler.setBaudRate(baud):
        handler.closePort()
        raise BusError(f"cannot set {baud} bps on {port}", "check --baud")
    return handler, sdk.PacketHandler(1.0)


def _read(port: Any, packet: Any, sid: int, name: str) -> int | None:
    addr, size = dt.REG[name]
    data, result, _ = packet.readTxRx(port, sid, addr, size)
    if result != sdk.COMM_SUCCESS or len(data) != size:
        return None
    return int.from_bytes(bytes(data), "little")


def scan(
    port: str,
    baud: int,
    ids: Sequence[int] = tuple(range(253)),
    progress: Callable[[], None] | None = None,
) -> list[ServoInfo]:
    """Every servo among ``ids`` that answers a ping, with what it reports."""
    handler, packet = open_bus(port, baud)
    found = []
    try:
        for sid in ids:
            model, result, error = packet.ping(handler, sid)
            if progress is not None:
                progress()
            if result != sdk.COMM_SUCCESS:
                handler.clearPort()
                continue
            firmware = _read(handler, packet, sid, "firmware")
            volts = _read(handler, packet, sid, "present_voltage")
            temp = _read(handler, packet, sid, "present_temperature")
            found.append(
                ServoInfo(
                    id=sid,
                    model=int(model),
                    firmware=-1 if firmware is None else firmware,
                    voltage_v=float("nan") if volts is None else volts / 10,
                    temperature_c=-1 if temp is None else temp,
                    error=int(error),
                )
            )
    finally:
        handler.closePort()
    return found


def scan_report(found: Sequence[ServoInfo], expected: Sequence[int]) -> dict[str, Any]:
    """Found servos against the ids a config expects: missing, unexpected, not DX-117."""
    ids = [s.id for s in found]
    return {
        "found": [
            {
                "id": s.id,
                "model": s.model,
                "firmware": s.firmware,
                "voltage_v": s.voltage_v,
                "temperature_c": s.temperature_c,
                "errors": s.errors,
            }
            for s in found
        ],
        "missing": [i for i in expected if i not in ids],
        "unexpected": [i for i in ids if i not in expected],
        "not_dx117": [s.id for s in found if s.model != dt.DX117_MODEL],
    }


def positive_move(leg: int, joint: int) -> str:
    """What a person does to move ``joint`` (0-2) of ``leg`` a little in its positive sense."""
    return (
        f"turn leg {leg} a little towards leg {(leg + 1) % N_LEGS} (J1)",
        f"raise leg {leg}'s thigh a little towards the ladder side, +x (J2)",
        f"bend leg {leg}'s knee a little so its foot moves towards the ladder side, +x (J3)",
    )[joint]


def calibrate(
    config: DynamixelConfig, ask: Callable[[str], None], tries: int = 3
) -> DynamixelConfig:
    """``config`` with the zeros and signs captured by hand (module docstring).

    ``ask(text)`` shows ``text`` and returns when the person has done it (Enter)."""
    import dataclasses  # noqa: PLC0415

    handler, packet = open_bus(config.port, config.baud)
    try:
        for sid in config.ids:
            result, _ = packet.write1ByteTxRx(handler, sid, dt.REG["torque_enable"][0], 0)
            if result != sdk.COMM_SUCCESS:
                raise BusError(f"servo {sid} did not take torque off", "run asterisk bus scan")
        ask(f"torque is off. Put the robot in the reference posture: {REFERENCE_TEXT}")
        at_reference = [_position(handler, packet, sid) for sid in config.ids]
        signs = []
        for k, sid in enumerate(config.ids):
            leg, joint = divmod(k, N_JOINTS)
            for _ in range(tries):
                ask(f"servo {sid}: {positive_move(leg, joint)}, hold it there")
                moved = _position(handler, packet, sid) - at_reference[k]
                if abs(moved) >= MIN_MOVE_COUNTS:
                    break
            else:
                raise BusError(
                    f"servo {sid} (leg {leg} J{joint + 1}) moved {moved} counts",
                    f"move it by {MIN_MOVE_COUNTS} counts (3 deg) or more; check its id",
                )
            signs.append(1 if moved > 0 else -1)
            ask(f"servo {sid}: back to the reference posture")
    finally:
        handler.closePort()
    ref = REFERENCE_POSTURE.reshape(-1)
    zeros = tuple(
        round(c - s * r / dt.RAD_PER_COUNT)
        for c, s, r in zip(at_reference, signs, ref, strict=True)
    )
    return dataclasses.replace(config, zeros=zeros, signs=tuple(signs))


def _position(handler: Any, packet: Any, sid: int) -> int:
    for _ in range(3):
        value = _read(handler, packet, sid, "present_position")
        if value is not None:
            return value
        handler.clearPort()
    raise BusError(f"servo {sid}: no position after 3 reads", "check its cable and power")


def check(config: DynamixelConfig, model: RobotModel) -> list[dict[str, Any]]:
    """Each joint's angle read through ``config`` against the reference posture [deg]."""
    handler, packet = open_bus(config.port, config.baud)
    try:
        counts = [_position(handler, packet, sid) for sid in config.ids]
    finally:
        handler.closePort()
    lo = np.tile(np.degrees(model.joint_min_rad), N_LEGS)
    hi = np.tile(np.degrees(model.joint_max_rad), N_LEGS)
    ref = np.degrees(REFERENCE_POSTURE.reshape(-1))
    rows = []
    for k, (sid, count) in enumerate(zip(config.ids, counts, strict=True)):
        angle = np.degrees(dt.from_counts(count, config.signs[k], config.zeros[k]))
        rows.append(
            {
                "id": sid,
                "leg": k // N_JOINTS,
                "joint": f"J{k % N_JOINTS + 1}",
                "count": count,
                "angle_deg": float(angle),
                "reference_deg": float(ref[k]),
                "off_deg": float(angle - ref[k]),
                "in_range": bool(lo[k] <= angle <= hi[k]),
            }
        )
    return rows


def config_toml(config: DynamixelConfig) -> str:
    """The bus config as TOML, the format :func:`~asterisk_logs.dynamixel.backend.load_config`
    reads."""

    def ints(values: Sequence[int]) -> str:
        return "[" + ", ".join(str(v) for v in values) + "]"

    c = config.compliance
    return (
        "# written by asterisk bus calibrate; zeros and signs captured in the reference posture\n"
        f'[bus]\nport = "{config.port}"\nbaud = {config.baud}\n'
        f"return_delay = {config.return_delay}\n"
        "[servos]  # 18 values each, leg-major (leg 0 J1, J2, J3, leg 1 ...)\n"
        f"ids = {ints(config.ids)}\nsigns = {ints(config.signs)}\nzeros = {ints(config.zeros)}\n"
        f"[compliance]\nmargin = {c.margin}\nslope = {c.slope}\npunch = {c.punch}\n"
        f"[safety]\nmax_step_rad = {config.max_step_rad}\n"
        f"torque_off_on_close = {str(config.torque_off_on_close).lower()}\n"
    )
