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

import itertools
import math
import operator
from dataclasses import dataclass, field

import numpy as np

from asterisk_logs.backend import Compliance
from asterisk_logs.errors import ParameterError
from asterisk_logs.kinematics import FloatArray, IntArray

__all__ = ["RAD_PER_COUNT", "ServoBank", "ServoModel"]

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
        shape = np.broadcast_shapes(np.shape(goal), np.shape(seen))
        err, mag = np.empty(shape), np.empty(shape)
        out: FloatArray = np.empty(np.broadcast_shapes(err.shape, np.shape(stiffness)))
        self._torque_into(goal, seen, stiffness, err, mag, out)
        return out

    def _torque_into(  # noqa: PLR0917 (the law and its three buffers)
        self,
        goal: FloatArray,
        seen: FloatArray,
        stiffness: FloatArray | float,
        err: FloatArray,
        mag: FloatArray,
        out: FloatArray,
    ) -> None:
        """:meth:`torque` into ``out``, with ``err`` and ``mag`` (goal's and seen's shape) for
        the error [counts] and its excess over the margin: no array allocated for the result."""
        np.subtract(goal, seen, out=err)
        np.divide(err, RAD_PER_COUNT, out=err)
        np.absolute(err, out=mag)
        np.subtract(mag, self.compliance.margin, out=mag)
        np.multiply(mag, self.stall_torque_nm / self.compliance.slope, out=out)
        np.multiply(out, stiffness, out=out)  # the ramp
        np.maximum(out, self.compliance.punch / 1023.0 * self.stall_torque_nm, out=out)
        np.minimum(out, self.stall_torque_nm, out=out)
        np.copyto(out, 0.0, where=np.logical_not(np.greater(mag, 0.0)))  # the dead band
        np.copysign(out, err, out=out)

    @staticmethod
    def quantise(q: FloatArray) -> FloatArray:
        """Angles as the encoder reports them: whole counts about count 512 (= 0 rad)."""
        result: FloatArray = np.round(q / RAD_PER_COUNT) * RAD_PER_COUNT
        return result


class ServoBank:
    """The realistic servos of a robot (18) in a physics step: :meth:`ServoModel.torque` of
    the angles they see, in preallocated buffers (numpy's allocations and wrappers cost more
    than the arithmetic on 18 values). From one step to the next most servos keep their encoder
    count and their goal, and so their torque: only the others' are computed again, on floats.
    """

    def __init__(self, servo: ServoModel, stiffness: FloatArray) -> None:
        self._servo = servo
        self._stiffness = np.asarray(stiffness, dtype=np.float64)
        n = self._stiffness.shape
        self._goal = np.zeros(n)
        self._counts = np.empty(n)
        # Bits (views as int64) to compare goals and counts exactly, the zeros' signs too.
        self._goal_bits: IntArray = self._goal.view(np.int64)
        self._count_bits: IntArray = self._counts.view(np.int64)
        self._kept: list[int] = []  # the count bits the torques are for ([]: no torques)
        self._moved: set[int] = set()  # servos given another goal since
        self._servos = range(self._stiffness.size)
        self._seen = np.empty(n)
        self._err = np.empty(n)
        self._mag = np.empty(n)
        self._torque = np.zeros(n)
        c = servo.compliance
        self._law = (
            servo.stall_torque_nm / c.slope,
            c.margin,
            c.punch / 1023.0 * servo.stall_torque_nm,
            servo.stall_torque_nm,
        )
        #: The goals and stiffnesses as floats, for _recompute.
        self._floats = ([float(v) for v in self._goal], [float(v) for v in self._stiffness])

    def set_goal(self, goal: FloatArray) -> None:
        """The goal positions [rad] from now on."""
        was: list[int] = self._goal_bits.tolist()
        self._goal[...] = goal
        now: list[int] = self._goal_bits.tolist()
        if now != was:
            floats = self._floats[0]
            for j in itertools.compress(self._servos, map(operator.ne, now, was)):
                floats[j] = self._goal.item(j)
                self._moved.add(j)

    @staticmethod
    def quantise(q: FloatArray) -> FloatArray:
        """:meth:`ServoModel.quantise` of an array (the same operations) into one new array."""
        seen: FloatArray = np.divide(q, RAD_PER_COUNT)
        seen.round(out=seen)
        np.multiply(seen, RAD_PER_COUNT, out=seen)
        return seen

    def torque(self, q: FloatArray) -> FloatArray:
        """The torques [N·m] for the true angles ``q`` [rad] (quantised as
        :meth:`ServoModel.quantise`); a buffer of the bank's, overwritten by the next call."""
        counts = self._counts
        np.divide(q, RAD_PER_COUNT, out=counts)
        counts.round(out=counts)
        bits: list[int] = self._count_bits.tolist()
        kept, moved = self._kept, self._moved
        if bits == kept and not moved:
            return self._torque
        changed = None  # no torques yet: all at once
        if kept:
            changed = list(itertools.compress(self._servos, map(operator.ne, bits, kept)))
            if moved:
                changed = list(moved.union(changed))
        if changed is not None and len(changed) <= _FEW_CHANGED:
            self._recompute(changed, counts)
        else:  # all at once
            np.multiply(counts, RAD_PER_COUNT, out=self._seen)
            self._servo._torque_into(
                self._goal, self._seen, self._stiffness, self._err, self._mag, self._torque
            )
        self._kept = bits
        moved.clear()
        return self._torque

    def _recompute(self, servos: list[int], counts: FloatArray) -> None:
        """:meth:`ServoModel._torque_into`'s operations on the floats of ``servos``: the same
        IEEE operations, the same bits (max/min as numpy's; a zero's sign is copysign's)."""
        gain, margin, punch, stall = self._law
        goal, stiffness = self._floats
        out = self._torque
        for j in servos:
            err = (goal[j] - counts.item(j) * RAD_PER_COUNT) / RAD_PER_COUNT
            mag = abs(err) - margin
            if mag > 0.0:
                t = mag * gain * stiffness[j]
                t = t if t >= punch or math.isnan(t) else punch
                t = t if t <= stall or math.isnan(t) else stall
            else:
                t = 0.0
            out[j] = math.copysign(t, err)


#: Up to this many servos whose counts changed are computed one by one (more: all at once).
_FEW_CHANGED = 6
