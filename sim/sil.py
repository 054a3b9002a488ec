"""Software in the loop: the bus emulator's servos backed by the MuJoCo simulation.

:class:`SilModel` is the emulator's ``model`` callback. On every read or write on the bus it
advances the simulation to the wall-clock time since it started (2.2 ms physics steps), with
the servos' goal positions as commands (counts -> rad, uncalibrated: count 512 = 0 rad, sign
+1, servo id 3·leg + joint), and puts the simulated joint angles into the present-position
registers (whole counts). So the Dynamixel backend drives the simulated robot through the wire
protocol, in real time.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from asterisk_logs.dynamixel import table as dt
from asterisk_logs.dynamixel.emulator import BusEmulator
from asterisk_logs.geometry import N_JOINTS, N_LEGS, RobotModel
from sim.backend import SimBackend
from sim.experiment import SETTLE_S
from sim.mjcf import Scene
from sim.servo import ServoModel

__all__ = ["SilModel"]

#: At most this much simulated time is caught up in one call [s] (a stalled caller).
MAX_CATCH_UP_S = 0.1


class SilModel:
    """The emulator callback (module docstring); ``backend`` is the simulation."""

    def __init__(self, model: RobotModel, realistic: bool = False) -> None:
        scene = Scene(model, ServoModel(model.stall_torque_nm, realistic=realistic))
        self.backend = SimBackend(scene)
        self.backend.settle(SETTLE_S)  # hanging still, as a real experiment starts
        #: Body height after settling [m] (truth, for checking a run).
        self.z0 = float(self.backend.truth().body_pos[2])
        self._steps = 0
        self._t0 = time.monotonic()
        self._lock = threading.Lock()
        self._ids = [3 * i + j for i in range(N_LEGS) for j in range(1, 4)]
        self._seeded = False

    def __call__(self, bus: BusEmulator) -> None:
        with self._lock:
            if not self._seeded:
                self._seed(bus)
            goals = np.array(
                [
                    bus.from_counts(i, dt.get(bus.servos[i].table, "goal_position"))
                    for i in self._ids
                ]
            )
            self.backend.write(goals.reshape(N_LEGS, N_JOINTS))
            dt_s = self.backend.scene.timestep_ns * 1e-9
            due = int((time.monotonic() - self._t0) / dt_s)
            most = int(MAX_CATCH_UP_S / dt_s)
            if due - self._steps > most:  # behind by more than we catch up: skip the rest
                self._steps = due - most
            if due > self._steps:
                self._step(due - self._steps)
            reading = self.backend.read()
            stall = self.backend.scene.servo.stall_torque_nm
            for i, angle, torque in zip(
                self._ids,
                reading.q.reshape(-1).tolist(),
                reading.effort.reshape(-1).tolist(),
                strict=True,
            ):
                table = bus.servos[i].table
                dt.put(table, "present_position", bus.to_counts(i, angle))
                load = min(round(abs(torque) / stall * 1023), 1023) | (0x400 if torque < 0 else 0)
                dt.put(table, "present_load", load)

    def _step(self, n: int) -> None:
        import mujoco  # noqa: PLC0415

        m, d = self.backend.model, self.backend.data
        for _ in range(n):
            mujoco.mj_step(m, d)
        self._steps += n

    def _seed(self, bus: BusEmulator) -> None:
        """Start with the goals at the simulated posture (a powered-on robot holds where it is)."""
        q = self.backend.read().q.reshape(-1)
        for i, angle in zip(self._ids, q.tolist(), strict=True):
            count = bus.to_counts(i, angle)
            for name in ("goal_position", "present_position"):
                dt.put(bus.servos[i].table, name, count)
        self._seeded = True
        self._t0 = time.monotonic()
