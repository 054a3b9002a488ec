"""The MuJoCo simulation as a :class:`asterisk_logs.backend.Backend`, with ground truth.

Physics runs ``scene.substeps`` steps of exactly period / substeps per control period; time is
kept in integer ns (tick x 17.6 ms), never accumulated in floats. Everything is deterministic:
the same scene and the same commands give the same bits.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from asterisk_logs.backend import CONTROL_PERIOD_NS, Compliance, Reading
from asterisk_logs.geometry import N_JOINTS, N_LEGS
from asterisk_logs.kinematics import FloatArray, IntArray
from sim.mjcf import HOOK_PARTS, Scene, to_mjcf
from sim.servo import ServoBank

__all__ = ["SimBackend", "Truth"]

_SHAPE = (N_LEGS, N_JOINTS)


@dataclass(frozen=True)
class Truth:
    """What only a simulator knows, at one instant (world frame, SI).

    ``body_pos`` (3,) [m], ``body_quat`` (4,) w x y z; ``foot_force`` (6, 3) [N] the total force
    the rungs exert on each hook; ``hook_rung`` (6,) index of the rung each hook touches (-1:
    none; the lowest if it touches two); ``tilt_rad`` angle between the body's z axis and up.
    ``hook_centre``, ``hook_base`` (6, 2) [m]: world (x, z) of each hook's centre and of the axis
    of its U's base, in the plane across the rungs (:func:`sim.experiment.rung_offsets` places
    the rungs in the hooks' frames from them); ``hook_y`` (6,) [m] the world y of each hook's
    centre (where a turned ladder's rungs cross its plane).
    """

    t_ns: int
    body_pos: FloatArray
    body_quat: FloatArray
    foot_force: FloatArray
    hook_rung: IntArray
    tilt_rad: float
    hook_centre: FloatArray
    hook_base: FloatArray
    hook_y: FloatArray


class SimBackend:
    """ASTERISK on the ladder in MuJoCo, started hooked in ``scene.start_posture()``."""

    def __init__(self, scene: Scene, q_start: FloatArray | None = None) -> None:
        self.scene = scene
        self.period_ns = CONTROL_PERIOD_NS
        #: The MJCF this simulation was built from (logs attach it).
        self.mjcf = to_mjcf(scene)
        self.model = mujoco.MjModel.from_xml_string(self.mjcf)
        self.data = mujoco.MjData(self.model)
        m = self.model
        names = [f"leg{i}/j{k + 1}" for i in range(N_LEGS) for k in range(N_JOINTS)]
        self._qadr = np.array([m.joint(n).qposadr[0] for n in names])
        self._vadr = np.array([m.joint(n).dofadr[0] for n in names])
        self._act = np.array([m.actuator(n).id for n in names])
        self._lo = np.tile(np.asarray(scene.model.joint_min_rad), N_LEGS)
        self._hi = np.tile(np.asarray(scene.model.joint_max_rad), N_LEGS)
        self._body = m.body("body").id
        self._hook_leg = np.full(m.ngeom, -1)
        self._rung_of = np.full(m.ngeom, -1)
        for i in range(N_LEGS):
            for part in HOOK_PARTS:
                self._hook_leg[m.geom(f"leg{i}/hook_{part}").id] = i
        for k in range(scene.n_rungs):
            self._rung_of[m.geom(f"rung{k}").id] = k
        self._foot_site = np.array([m.site(f"leg{i}/foot").id for i in range(N_LEGS)])
        self._hook_base = np.array([m.geom(f"leg{i}/hook_base").id for i in range(N_LEGS)])
        if q_start is None:
            q0, goal = scene.initial_posture(), scene.start_goal()
        else:
            q0 = goal = np.asarray(q_start, dtype=np.float64)
        self.data.qpos[self._qadr] = q0.reshape(-1)
        self._goal = goal.reshape(-1).copy()
        self._servo = scene.servo
        #: Each servo's spring over the nominal one (a perturbed scene's spread of units).
        self._stiffness = scene.stiffness().reshape(-1)
        self._bank = ServoBank(self._servo, self._stiffness)
        self._bank.set_goal(self._goal)
        # The joints' entries of qpos, qvel and ctrl: slices (views) where they run in order.
        self._qsel, self._vsel, self._csel = (
            _index(a) for a in (self._qadr, self._vadr, self._act)
        )
        self._apply_gains()
        self._set_ctrl()
        mujoco.mj_forward(m, self.data)
        self._t_ns = 0
        self._f6 = np.zeros(6)

    # ------------------------------------------------------------ protocol
    def read(self) -> Reading:
        """Joint angles (quantised to counts in realistic mode), velocities, actuator torques."""
        d = self.data
        q = d.qpos[self._qsel]
        return Reading(
            t_ns=self._t_ns,
            q=(self._bank.quantise(q) if self._servo.realistic else np.array(q)).reshape(_SHAPE),
            dq=np.array(d.qvel[self._vsel]).reshape(_SHAPE),
            effort=np.array(d.actuator_force[self._csel]).reshape(_SHAPE),
            fresh=np.ones(_SHAPE, dtype=bool),
        )

    def write(self, q_cmd: FloatArray) -> None:
        """Set the goal positions (6, 3) [rad], clamped to the joint ranges."""
        goal = np.asarray(q_cmd, dtype=np.float64).reshape(-1)
        if goal.shape != (N_LEGS * N_JOINTS,) or not np.all(np.isfinite(goal)):
            raise ValueError("q_cmd must be 18 finite joint angles")
        self._goal = np.clip(goal, self._lo, self._hi)
        self._bank.set_goal(self._goal)
        self._set_ctrl()

    @property
    def last_sent(self) -> FloatArray:
        """The goal positions (6, 3) in force, after clamping to the joint ranges."""
        return self._goal.reshape(_SHAPE).copy()

    def set_compliance(self, compliance: Compliance) -> None:
        """Change every servo's compliance (the spring rate of the ideal mode follows the slope)."""
        self._servo = dataclasses.replace(self._servo, compliance=compliance)
        self._bank = ServoBank(self._servo, self._stiffness)
        self._apply_gains()
        self._bank.set_goal(self._goal)

    def wait_period(self) -> None:
        """Advance the physics by one control period."""
        m, d = self.model, self.data
        if self._servo.realistic:
            for _ in range(self.scene.substeps):
                self._set_ctrl()
                mujoco.mj_step(m, d)
        else:
            for _ in range(self.scene.substeps):
                mujoco.mj_step(m, d)
        self._t_ns += self.period_ns

    def settle(self, seconds: float) -> None:
        """Hold the current goals for ``seconds`` (whole periods), then restart the clock at 0.

        Used before a run, so that it starts from a robot hanging still in its hooks.
        """
        for _ in range(round(seconds / (self.period_ns * 1e-9))):
            self.wait_period()
        self._t_ns = 0

    def close(self) -> None:
        """Nothing to release (the simulation keeps its state for inspection)."""

    # ------------------------------------------------------------ ground truth
    @property
    def t_ns(self) -> int:
        """Simulation time [ns]."""
        return self._t_ns

    def truth(self) -> Truth:
        """Body pose, per-hook contact forces and touched rungs now."""
        m, d = self.model, self.data
        force = np.zeros((N_LEGS, 3))
        rung = np.full(N_LEGS, -1)
        for c in range(d.ncon):
            con = d.contact[c]
            g1, g2 = int(con.geom1), int(con.geom2)
            leg, other, sign = self._hook_leg[g2], g1, 1.0  # the force on geom2 from geom1
            if leg < 0:
                leg, other, sign = self._hook_leg[g1], g2, -1.0
            if leg < 0 or self._rung_of[other] < 0:
                continue
            mujoco.mj_contactForce(m, d, c, self._f6)
            force[leg] += sign * (con.frame.reshape(3, 3).T @ self._f6[:3])
            k = int(self._rung_of[other])
            rung[leg] = k if rung[leg] < 0 else min(rung[leg], k)
        quat = np.array(d.xquat[self._body])
        feet = d.site_xpos[self._foot_site]  # a copy (fancy index): each hook centre
        z_axis = d.xmat[self._body].reshape(3, 3)[:, 2]
        return Truth(
            t_ns=self._t_ns,
            body_pos=np.array(d.xpos[self._body]),
            body_quat=quat,
            foot_force=force,
            hook_rung=rung,
            tilt_rad=float(np.arccos(np.clip(z_axis[2], -1.0, 1.0))),
            hook_centre=feet[:, ::2],  # (x, z): the rungs run along y
            hook_base=d.geom_xpos[self._hook_base][:, ::2],
            hook_y=feet[:, 1],
        )

    # ------------------------------------------------------------ internals
    def _apply_gains(self) -> None:
        if self._servo.realistic:
            return
        kp = self._servo.kp * self._stiffness
        self.model.actuator_gainprm[self._act, 0] = kp
        self.model.actuator_biasprm[self._act, 1] = -kp

    def _set_ctrl(self) -> None:
        d = self.data
        if self._servo.realistic:
            d.ctrl[self._csel] = self._bank.torque(d.qpos[self._qsel])
        else:
            d.ctrl[self._csel] = self._goal


def _index(addresses: IntArray) -> slice | IntArray:
    """A slice for addresses that run in order (indexing with it gives a view), else them."""
    a = [int(i) for i in addresses]
    return slice(a[0], a[-1] + 1) if a == list(range(a[0], a[0] + len(a))) else addresses
