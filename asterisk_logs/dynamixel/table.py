"""The DX-117 control table and unit conversions, in one place (ROBOTIS e-manual).

Used by the Dynamixel backend and by the bus emulator. Register: (address, size in bytes).
"""

from __future__ import annotations

import math

from asterisk_logs.errors import ParameterError

__all__ = [
    "BAUD_TOLERANCE",
    "CENTRE",
    "COUNTS",
    "DX117_MODEL",
    "RAD_PER_COUNT",
    "REG",
    "baud_register",
    "check_return_delay",
    "defaults",
    "from_counts",
    "to_counts",
]

#: Model number of the DX-117 (register 0).
DX117_MODEL = 117
#: Positions 0..1023 over 300°.
COUNTS = 1024
RAD_PER_COUNT = math.radians(300.0 / 1023.0)
#: Count of 0 rad for an uncalibrated joint.
CENTRE = 512

#: name -> (address, bytes)
REG: dict[str, tuple[int, int]] = {
    "model_number": (0, 2),
    "firmware": (2, 1),
    "id": (3, 1),
    "baud_rate": (4, 1),
    "return_delay_time": (5, 1),
    "cw_angle_limit": (6, 2),
    "ccw_angle_limit": (8, 2),
    "temperature_limit": (11, 1),
    "min_voltage": (12, 1),
    "max_voltage": (13, 1),
    "max_torque": (14, 2),
    "status_return_level": (16, 1),
    "alarm_led": (17, 1),
    "shutdown": (18, 1),
    "torque_enable": (24, 1),
    "led": (25, 1),
    "cw_compliance_margin": (26, 1),
    "ccw_compliance_margin": (27, 1),
    "cw_compliance_slope": (28, 1),
    "ccw_compliance_slope": (29, 1),
    "goal_position": (30, 2),
    "moving_speed": (32, 2),
    "torque_limit": (34, 2),
    "present_position": (36, 2),
    "present_speed": (38, 2),
    "present_load": (40, 2),
    "present_voltage": (42, 1),
    "present_temperature": (43, 1),
    "registered": (44, 1),
    "moving": (46, 1),
    "lock": (47, 1),
    "punch": (48, 2),
}
#: Size of the table the emulator keeps (the last register ends at 49).
TABLE_SIZE = 50
#: Error bits of a status packet.
ERR_VOLTAGE, ERR_ANGLE, ERR_OVERHEAT, ERR_RANGE, ERR_CHECKSUM, ERR_OVERLOAD, ERR_INSTRUCTION = (
    1,
    2,
    4,
    8,
    16,
    32,
    64,
)


#: Baud rate error a UART tolerates (ROBOTIS e-manual: up to 3 %).
BAUD_TOLERANCE = 0.03
#: Return Delay Time (register 5) is a byte of 2 µs counts; 255 is not a valid setting.
RETURN_DELAY_MAX = 254


def baud_register(baud: float) -> int:
    """Register 4's value for ``baud`` bps (baud = 2,000,000 / (value + 1), value 0..254);
    ParameterError if no value is within :data:`BAUD_TOLERANCE` of it."""
    if not (isinstance(baud, int | float) and math.isfinite(baud) and baud > 0):
        raise ParameterError(
            f"baud rate {baud!r}", "give a DX-117 rate, e.g. 1000000 (default) or 57600 (factory)"
        )
    value = min(max(round(2_000_000 / baud) - 1, 0), 254)
    actual = 2_000_000 / (value + 1)
    if abs(actual - baud) > BAUD_TOLERANCE * baud:
        raise ParameterError(
            f"baud rate {baud:g} bps is not one a DX-117 can set (nearest {actual:.0f})",
            "give 2000000 / (n + 1) for n = 0..254, e.g. 1000000 (default) or 57600 (factory)",
        )
    return value


def check_return_delay(value: int) -> int:
    """Return ``value`` if it is a valid Return Delay Time (0..254, x 2 µs), else raise."""
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= RETURN_DELAY_MAX:
        raise ParameterError(
            f"return delay {value!r}",
            f"give 0..{RETURN_DELAY_MAX} (x 2 µs; 0 is fastest, factory 250 = 500 µs)",
        )
    return value


def defaults(servo_id: int) -> bytearray:
    """A DX-117's control table after power-on (factory values, e-manual)."""
    t = bytearray(TABLE_SIZE)
    values = {
        "model_number": DX117_MODEL,
        "firmware": 24,
        "id": servo_id,
        "baud_rate": 34,  # 57,600 bps
        "return_delay_time": 250,  # 500 µs
        "cw_angle_limit": 0,
        "ccw_angle_limit": 1023,
        "temperature_limit": 80,
        "min_voltage": 60,
        "max_voltage": 190,
        "max_torque": 1023,
        "status_return_level": 2,
        "alarm_led": 4,
        "shutdown": 4 | 32,
        "cw_compliance_margin": 1,
        "ccw_compliance_margin": 1,
        "cw_compliance_slope": 32,
        "ccw_compliance_slope": 32,
        "goal_position": CENTRE,
        "torque_limit": 1023,
        "present_position": CENTRE,
        "present_voltage": 120,
        "present_temperature": 35,
        "punch": 32,
    }
    for name, value in values.items():
        put(t, name, value)
    return t


def put(table: bytearray, name: str, value: int) -> None:
    """Write a register (little endian)."""
    addr, size = REG[name]
    table[addr : addr + size] = int(value).to_bytes(size, "little")


def get(table: bytes | bytearray, name: str) -> int:
    """Read a register."""
    addr, size = REG[name]
    return int.from_bytes(table[addr : addr + size], "little")


def to_counts(angle_rad: float, sign: int = 1, zero: int = CENTRE) -> int:
    """Joint angle [rad] -> goal position count (clamped to 0..1023)."""
    return min(max(round(zero + sign * angle_rad / RAD_PER_COUNT), 0), COUNTS - 1)


def from_counts(count: int, sign: int = 1, zero: int = CENTRE) -> float:
    """Present position count -> joint angle [rad]."""
    return sign * (count - zero) * RAD_PER_COUNT
