"""The MuJoCo simulation as a :class:`asterisk_logs.backend.Backend`, with ground truth.

Physics runs ``scene.substeps`` steps of exactly period / substeps per control period; time is
kept in integer ns (tick x 17.6 ms), never accumulated in floats. Everything is deterministic:
the same scene and the same commands give the same bits.
"""

from __future__ import annotations

import dataclasses
import itertools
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
_ALL_FRESH = np.ones(_SHAPE, dtype=bool)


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
        self._contact_pairs()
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
            fresh=_ALL_FRESH.copy(),
        )

    def write(self, q_cmd: FloatArray) -> None:
        """Set the goal positions (6, 3) [rad], clamped to the joint ranges."""
        goal = np.asarray(q_cmd, dtype=np.float64).reshape(-1)
        if goal.shape != (N_LEGS * N_JOINTS,) or not np.isfinite(goal).all():
            raise ValueError("q_cmd must be 18 finite joint angles")
        self._goal = goal.clip(self._lo, self._hi)  # np.clip, one call less
        if self._servo.realistic:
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
        if self._servo.realistic:  # _set_ctrl inlined: it runs every physics step
            qpos, ctrl, qsel, csel, bank = d.qpos, d.ctrl, self._qsel, self._csel, self._bank
            for _ in range(self.scene.substeps):
                ctrl[csel] = bank.torque(qpos[qsel])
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
        d = self.data
        force = [[0.0, 0.0, 0.0] for _ in range(N_LEGS)]
        rung = [-1] * N_LEGS
        for (leg, k, sign), f in self._hook_contacts():
            row = force[leg]  # += sign * f, as numpy did it on the row
            row[0] += sign * f[0]
            row[1] += sign * f[1]
            row[2] += sign * f[2]
            rung[leg] = k if rung[leg] < 0 else min(rung[leg], k)
        feet = d.site_xpos[self._foot_site]  # a copy (fancy index): each hook centre
        body = self._body
        return Truth(
            t_ns=self._t_ns,
            body_pos=d.xpos[body].copy(),
            body_quat=d.xquat[body].copy(),
            foot_force=np.array(force),
            hook_rung=np.array(rung),
            # the body z axis's z (xmat[2, 2]); min/max as np.clip's (the same bits), cheaper
            tilt_rad=float(np.arccos(min(max(float(d.xmat[body, 8]), -1.0), 1.0))),
            hook_centre=feet[:, ::2],  # (x, z): the rungs run along y
            hook_base=d.geom_xpos[self._hook_base][:, ::2],
            hook_y=feet[:, 1],
        )

    # ------------------------------------------------------------ internals
    def _hook_contacts(self) -> list[tuple[tuple[int, int, float], list[float]]]:
        """Per contact of a hook with a rung, in MuJoCo's order: (leg, rung, sign) and the force
        between them (world frame) [N]; the force on the hook is sign x that."""
        n = self.data.ncon
        if not n:
            return []
        con = self.data.contact
        which = self._pair[con.geom1, con.geom2].tolist()
        hits = [c for c in range(n) if which[c] >= 0]
        if not hits:
            return []
        m, d = self.model, self.data
        f6 = np.zeros((n, 6))
        for c in hits:
            mujoco.mj_contactForce(m, d, c, f6[c])
        # Each contact frame's transpose times its force: the stacked matmul makes the gemv call
        # of frame.reshape(3, 3).T @ f6[:3] per contact (the same strides, the same bits).
        frames = con.frame.reshape(n, 3, 3).transpose(0, 2, 1)
        world = (frames @ f6[:, :3, None])[:, :, 0].tolist()
        return [(self._pairs[which[c]], world[c]) for c in hits]

    def _contact_pairs(self) -> None:
        """``_pair[g1, g2]``: for a contact of geoms g1, g2, the index in ``_pairs`` of its
        (leg, rung, sign) if it is a hook's on a rung, else -1. Sign +1: geom2 is the hook (the
        force on geom2 from geom1 is the hook's), -1: geom1 is."""
        hooks, rungs = np.flatnonzero(self._hook_leg >= 0), np.flatnonzero(self._rung_of >= 0)
        self._pairs: list[tuple[int, int, float]] = []
        self._pair = np.full((len(self._hook_leg),) * 2, -1)
        for h, r in itertools.product(hooks.tolist(), rungs.tolist()):
            leg, k = int(self._hook_leg[h]), int(self._rung_of[r])
            for g1, g2, sign in ((r, h, 1.0), (h, r, -1.0)):
                self._pair[g1, g2] = len(self._pairs)
                self._pairs.append((leg, k, sign))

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
