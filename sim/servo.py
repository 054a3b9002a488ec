"""DX-117-like position servo: compliance spring with torque saturation, and a realistic mode.

The DX-117 (ROBOTIS e-manual) applies no torque while the position error is within the
compliance *margin*, then a torque that rises over the compliance *slope* to its maximum, at
least the *punch*. The paper reads that spring back as a force signal (IV-A).

* ideal (default): a linear spring, kp = stall torque / slope, saturated at the stall torque;
  MuJoCo's own position actuator evaluates it inside every physics step.
* realistic: margin dead band, punch, 0.29° encoder quantisation of the angle the servo sees
  and reports, and gear friction (MuJoCo ``frictionloss``); the torque law runs in Python every
  physics step, which costs speed (benchmarks/sim.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from asterisk_logs.backend import Compliance
from asterisk_logs.errors import ParameterError
from asterisk_logs.kinematics import FloatArray

__all__ = ["RAD_PER_COUNT", "ServoModel"]

#: DX-117 position resolution: 1023 counts over 300° (e-manual) [rad/count].
RAD_PER_COUNT = math.radians(300.0 / 1023.0)
#: Count 512 is the servo's centre, 0 rad of the uncalibrated joint.
CENTRE_COUNT = 512


@dataclass(frozen=True)
class ServoModel:
    """Servo parameters of the simulation, with their sources.

    ``stall_torque_nm``: DX-117 datasheet (geometry file ``servo.stall_torque``).
    ``damping``: joint viscous damping [N·m·s/rad], a MuJoCo prototype of the hanging robot
    (0.3 worked; docs/simulation.md).
    ``armature``: reflected rotor inertia [kg·m²], the same prototype (0.003; without it the
    stiff servos blew up).
    ``friction_nm``: gear friction in realistic mode [N·m], estimate (1.4 % of stall).
    """

    stall_torque_nm: float
    compliance: Compliance = field(default_factory=Compliance)
    realistic: bool = False
    damping: float = 0.3
    armature: float = 0.003
    friction_nm: float = 0.05

    def __post_init__(self) -> None:
        if not self.stall_torque_nm > 0:
            raise ParameterError(f"stall torque {self.stall_torque_nm} N·m", "give > 0")
        for name in ("damping", "armature", "friction_nm"):
            if not getattr(self, name) >= 0:
                raise ParameterError(f"servo {name} = {getattr(self, name)}", "give >= 0")

    @property
    def kp(self) -> float:
        """Spring rate: the stall torque over the compliance slope [N·m/rad] (slope 32: 22.6)."""
        return self.stall_torque_nm / (self.compliance.slope * RAD_PER_COUNT)

    def torque(
        self, goal: FloatArray, seen: FloatArray, stiffness: FloatArray | float = 1.0
    ) -> FloatArray:
        """Realistic-mode torque [N·m] for goal and (quantised) seen angles, any shape;
        ``stiffness`` scales each servo's slope (a unit stiffer or softer than the nominal)."""
        err_counts = (goal - seen) / RAD_PER_COUNT
        mag = np.abs(err_counts) - self.compliance.margin
        ramp = mag * (self.stall_torque_nm / self.compliance.slope) * stiffness
        punch = self.compliance.punch / 1023.0 * self.stall_torque_nm
        out = np.minimum(np.maximum(ramp, punch), self.stall_torque_nm)
        out = np.where(mag > 0.0, out, 0.0)
        result: FloatArray = np.copysign(out, err_counts)
        return result

    @staticmethod
    def quantise(q: FloatArray) -> FloatArray:
        """Angles as the encoder reports them: whole counts about count 512 (= 0 rad)."""
        result: FloatArray = np.round(q / RAD_PER_COUNT) * RAD_PER_COUNT
        return result
