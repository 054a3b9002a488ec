"""The backend protocol: what the control loop needs from a robot, simulated or real.

One cycle of the loop (:func:`asterisk_logs.loop.run`)::

    reading = backend.read()            # measured joints, stamped with the backend's clock
    q_cmd = controller.step(reading.q, d_move)
    backend.write(q_cmd)
    backend.wait_period()               # sim: advance physics one period; hardware: sleep

The MuJoCo simulation (``sim.backend.SimBackend``) and the Dynamixel backend implement it. Angles
are joint angles of the kinematic model [rad], shape (6, 3) (legs 0–5, joints J1–J3).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from asterisk_logs.errors import ParameterError
from asterisk_logs.kinematics import BoolArray, FloatArray

__all__ = [
    "CONTROL_PERIOD_NS",
    "Backend",
    "Compliance",
    "Reading",
]

#: The paper's control period, 17.6 ms (IV-D) [ns].
CONTROL_PERIOD_NS = 17_600_000


@dataclass(frozen=True)
class Reading:
    """One read of all joints.

    ``t_ns``: backend time [ns] (simulation: sim time; hardware: monotonic clock).
    ``q`` (6, 3) [rad], ``dq`` (6, 3) [rad/s], ``effort`` (6, 3) [N·m] (servo load).
    ``fresh`` (6, 3): the value was read on this cycle (False: a failed or stale read; ``q``
    then holds the last good value and must not be taken as new).
    """

    t_ns: int
    q: FloatArray
    dq: FloatArray
    effort: FloatArray
    fresh: BoolArray

    @property
    def all_fresh(self) -> bool:
        """Every joint was read on this cycle."""
        return bool(np.all(self.fresh))


@dataclass(frozen=True)
class Compliance:
    """Dynamixel compliance settings, the servo's spring (the paper's force signal).

    In servo counts (0.29° each, DX-117 manual): ``margin`` the dead band around the goal where
    no torque is applied; ``slope`` the error over which torque ramps up to the maximum;
    ``punch`` the minimum torque outside the margin, in units of 1/1023 of the maximum.
    Defaults: the DX-117 factory settings (margin 1, slope 32, punch 32).
    """

    margin: int = 1
    slope: int = 32
    punch: int = 32

    def __post_init__(self) -> None:
        if not 0 <= self.margin <= 254:
            raise ParameterError(f"compliance margin {self.margin}", "give 0..254 counts")
        if not 1 <= self.slope <= 254:
            raise ParameterError(f"compliance slope {self.slope}", "give 1..254 counts")
        if not 0 <= self.punch <= 1023:
            raise ParameterError(f"punch {self.punch}", "give 0..1023")


@runtime_checkable
class Backend(Protocol):
    """A robot the control loop can drive (module docstring)."""

    #: Control period [ns]; the loop runs one controller step per period.
    period_ns: int

    def read(self) -> Reading:
        """Measured joint angles, velocities and efforts now."""
        ...

    def write(self, q_cmd: FloatArray) -> None:
        """Send joint goal positions (6, 3) [rad] (clamped by the backend to its limits)."""
        ...

    def set_compliance(self, compliance: Compliance) -> None:
        """Set every servo's compliance margin, slope and punch."""
        ...

    @property
    def last_sent(self) -> FloatArray:
        """The goal positions (6, 3) [rad] the last write() sent, after the backend's clamping."""
        ...

    def wait_period(self) -> None:
        """Let one control period pass (simulation: step the physics)."""
        ...

    def close(self) -> None:
        """Stop: hold or release the servos as configured, free the port."""
        ...
