"""MJCF of ASTERISK hanging on a vertical ladder, generated from the geometry file.

Frames follow :mod:`asterisk_logs.kinematics`: world x towards the ladder, z up; the body starts
at (0, 0, ``base_height``) with its frame aligned to the world. Leg i: body ``leg{i}/coxa`` at J1,
turned by φ_i about -x so that its z axis is u(φ_i); hinges ``leg{i}/j1`` about -x, ``j2`` and
``j3`` about the leg's y axis; the hook centre is the site ``leg{i}/foot``, ``tibia`` beyond J3.

The U-hook is one solid piece around the hook centre, parallel to the rungs: the base on the
hook's closed side (the supporting direction of paper IV-B) and two prongs along the tibia, each
a plate from the base past the rung with rounded rods at its root and its tip, so the rung can
leave only through the open side and cannot sink between the rods.
Only hook-rung pairs collide (contype 1 on hooks, conaffinity 1 on rungs; everything else 0).
Settings of a MuJoCo prototype of the hanging robot (docs/simulation.md): implicitfast,
elliptic cones, condim 3, friction 0.5, solref 2 x timestep, armature and damping of the servo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from asterisk_logs.analysis.lift import lift_postures
from asterisk_logs.backend import CONTROL_PERIOD_NS
from asterisk_logs.errors import ParameterError
from asterisk_logs.geometry import N_JOINTS, N_LEGS, UPPER_LEGS, RobotModel
from asterisk_logs.kinematics import FloatArray, kinematics
from sim.perturb import Perturbation
from sim.servo import ServoModel

__all__ = ["HOOK_PARTS", "HookShape", "Scene", "hook_closed_sides", "scene_for", "to_mjcf"]


#: The geoms of one hook (``leg{i}/hook_{part}``): rods, then the plates between them.
HOOK_PARTS = (
    "base",
    "near",
    "far",
    "near_tip",
    "far_tip",
    "base_plate",
    "near_plate",
    "far_plate",
)


#: The hook's play a scene may have [m]: 0.5 mm (barely fits its rung) to 10 mm (loose).
HOOK_GAP_RANGE_M = (0.0005, 0.010)


@dataclass(frozen=True)
class HookShape:
    """The U-hook: rounded rods joined by plates (estimates: the paper shows the hook only in
    photos).

    ``rod_radius_m`` 3 mm; ``gap_m`` clearance between the rung and each capsule, 2.5 mm (the
    play a hook placed from proprioception needs: the climbing gait meets the rung to a few mm);
    ``half_width_m`` half the hook's width along the rung, 12 mm. ``depth``: how far the prongs
    reach past the rung centre towards the open side, in units of the base's distance (1: the
    rung must travel two rod distances to leave; a shallower U lets a rotating hook lose its rung).
    """

    rod_radius_m: float = 0.003
    gap_m: float = 0.0025
    half_width_m: float = 0.012
    depth: float = 1.0

    def __post_init__(self) -> None:
        lo, hi = HOOK_GAP_RANGE_M
        if not lo <= self.gap_m <= hi:
            raise ParameterError(f"hook gap {self.gap_m} m", f"give {lo}..{hi} m of play")


@dataclass(frozen=True)
class Scene:
    """What the simulation is built from: robot, ladder size, servo and time step.

    ``n_rungs`` rungs; the lower legs start on rung ``lower_rung`` (0 = the lowest), the upper legs
    on the one above. ``substeps`` physics steps per 17.6 ms control period (8: 2.2 ms, the
    prototype's 2 ms made an exact fraction of the period).
    """

    model: RobotModel
    servo: ServoModel
    n_rungs: int = 4
    lower_rung: int = 1
    base_height_m: float = 1.0
    substeps: int = 8
    hook: HookShape = field(default_factory=HookShape)
    friction: float = 0.5
    #: The drawn world (``--seed``): rungs, ladder tilt, mass, compliance, start; None: nominal.
    perturbation: Perturbation | None = None

    def __post_init__(self) -> None:
        if self.perturbation is not None and self.perturbation.n_rungs != self.n_rungs:
            raise ParameterError(
                f"a perturbation drawn for {self.perturbation.n_rungs} rungs on a ladder of "
                f"{self.n_rungs}",
                "draw it for this scene (sim.perturb.draw(seed, scene.n_rungs))",
            )
        if not 2 <= self.n_rungs <= 50:
            raise ParameterError(f"n_rungs = {self.n_rungs}", "give 2..50 rungs")
        if not 0 <= self.lower_rung <= self.n_rungs - 2:
            raise ParameterError(
                f"lower_rung = {self.lower_rung} with {self.n_rungs} rungs",
                "the upper legs need a rung above it: give 0..n_rungs-2",
            )
        if self.substeps < 1 or CONTROL_PERIOD_NS % self.substeps:
            raise ParameterError(
                f"substeps = {self.substeps}",
                "give a divisor of 17,600,000 ns (8 gives 2.2 ms steps)",
            )
        start = lift_postures(self.model, 2)
        if not start.reachable[0].all():
            legs = [int(i) for i in np.flatnonzero(~start.reachable[0])]
            raise ParameterError(
                f"the start posture of the lift is out of reach for rung spacing "
                f"{self.model.ladder.rung_spacing_m * 1e3:.0f} mm (legs {legs})",
                "use a rung spacing the legs reach (250-380 mm with the packaged geometry)",
            )

    @property
    def timestep_ns(self) -> int:
        """Physics time step [ns], an exact fraction of the control period."""
        return CONTROL_PERIOD_NS // self.substeps

    def rung_heights_m(self) -> list[float]:
        """World z of every rung: the lower legs' rung at the start is at body height h."""
        spacing = self.model.ladder.rung_spacing_m
        z_lower = self.base_height_m + self.model.upper_rung_end_height_m
        return [z_lower + (k - self.lower_rung) * spacing for k in range(self.n_rungs)]

    def start_posture(self) -> FloatArray:
        """Joint angles (6, 3) at the start of the lift: hooks at the rung centres (the nominal
        ladder; the hooks' closed sides are built for it)."""
        q: FloatArray = lift_postures(self.model, 2).q[0]
        return q

    def rung_lines(self) -> tuple[FloatArray, FloatArray]:
        """Every rung's axis in the world: a point (n, 3) [m] on it at y = 0 and its unit
        direction (n, 3). Nominal: along y at x = d; perturbed: each rung moved in height and
        distance, then the ladder turned by its yaw and pitch about the start's lower rung."""
        d = self.model.ladder.body_distance_m
        z = np.array(self.rung_heights_m())
        points = np.column_stack((np.full_like(z, d), np.zeros_like(z), z))
        along = np.tile(np.array([0.0, 1.0, 0.0]), (self.n_rungs, 1))
        p = self.perturbation
        if p is None:
            return points, along
        points[:, 0] += np.array(p.rung_dx_m)
        points[:, 2] += np.array(p.rung_dz_m)
        pivot = np.array([d, 0.0, z[self.lower_rung]])
        rot = _rot_z(p.ladder_yaw_rad) @ _rot_y(p.ladder_pitch_rad)
        return pivot + (points - pivot) @ rot.T, along @ rot.T

    def rung_sections(self, y: FloatArray) -> FloatArray:
        """(m, n, 2) world (x, z) where each of the n rungs' axes crosses the planes y [m] (m,)."""
        points, along = self.rung_lines()
        t = (np.asarray(y, dtype=np.float64)[:, None] - points[None, :, 1]) / along[None, :, 1]
        xz = points[None, :, ::2] + t[..., None] * along[None, :, ::2]
        return np.asarray(xz)

    def initial_posture(self) -> FloatArray:
        """Joint angles (6, 3) the simulation starts in: every hook centred on its rung (the
        perturbed ones too), the body at its start pose, square to the world."""
        if self.perturbation is None:
            return self.start_posture()
        k = kinematics(self.model)
        feet = k.forward(self.start_posture())
        rung = np.array(
            [self.lower_rung + (1 if leg in UPPER_LEGS else 0) for leg in range(N_LEGS)]
        )
        xz = self.rung_sections(feet[:, 1])[np.arange(N_LEGS), rung]
        target = np.column_stack((xz[:, 0], feet[:, 1], xz[:, 1] - self.base_height_m))
        sol = k.inverse(target)
        if not sol.reachable.all():
            raise ParameterError(
                "the perturbed rungs are out of the start posture's reach (legs "
                f"{[int(i) for i in np.flatnonzero(~sol.reachable)]})",
                "use smaller perturbation bounds or another seed",
            )
        return sol.q

    def start_goal(self) -> FloatArray:
        """The servos' goals (6, 3) [rad] at the start: the initial posture plus the drawn
        start offsets (in the joint ranges)."""
        q = self.initial_posture()
        if self.perturbation is not None:
            q = q + self.perturbation.start_offset()
        lo, hi = np.asarray(self.model.joint_min_rad), np.asarray(self.model.joint_max_rad)
        return np.asarray(np.clip(q, lo, hi))

    def stiffness(self) -> FloatArray:
        """(6, 3) each servo's spring over the nominal one (1 / its compliance scale)."""
        if self.perturbation is None:
            return np.ones((N_LEGS, N_JOINTS))
        return np.asarray(1.0 / self.perturbation.compliance_array())


def scene_rungs(rungs: int) -> int:
    """Rungs of the ladder for an experiment that climbs ``rungs`` rungs: one below the
    start, the two it starts on, one more per rung climbed and one above the top (at least 4)."""
    return 4 if rungs <= 1 else 4 + rungs


def scene_for(
    model: RobotModel,
    servo: ServoModel,
    rungs: int = 1,
    perturbation: Perturbation | None = None,
    hook: HookShape | None = None,
) -> Scene:
    """The scene for an experiment that climbs ``rungs`` rungs (:func:`scene_rungs`)."""
    shape = hook or HookShape()
    return Scene(model, servo, scene_rungs(rungs), perturbation=perturbation, hook=shape)


def _rot_z(a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_y(a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def hook_closed_sides(model: RobotModel, q: FloatArray) -> FloatArray:
    """Per leg ±1: the hook's closed side along the tibia frame's x axis, at posture ``q``.

    The supporting direction s_d (kinematics) expressed in the tibia frame; a rigid hook keeps it.
    """
    k = kinematics(model)
    s_d = k.supporting_direction(q)
    psi = k.phi + q[:, 0]
    q23 = q[:, 1] + q[:, 2]
    # tibia-frame x axis in the body frame: (cos q23, -sin q23 sin ψ, -sin q23 cos ψ)
    x_t_x = np.cos(q23)
    x_t_z = -np.sin(q23) * np.cos(psi)
    out: FloatArray = np.sign(s_d[:, 0] * x_t_x + s_d[:, 1] * x_t_z)
    return out


def _f(v: float) -> str:
    return f"{v:.9g}"


def _vec(*v: float) -> str:
    return " ".join(_f(x) for x in v)


def to_mjcf(scene: Scene) -> str:
    """The MJCF document of the scene (every element named)."""
    m = scene.model
    servo = scene.servo
    hook = scene.hook
    dt = scene.timestep_ns * 1e-9
    rung_r = m.ladder.rung_diameter_m / 2.0
    d = m.ladder.body_distance_m
    reach = hook.rod_radius_m + rung_r + hook.gap_m
    sides = hook_closed_sides(m, scene.start_posture())
    width = 0.35
    lines = [
        '<mujoco model="asterisk_ladder">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option timestep="{_f(dt)}" integrator="implicitfast" cone="elliptic"/>',
        "  <default>",
        '    <geom contype="0" conaffinity="0" condim="3" '
        f'friction="{_f(scene.friction)} 0.005 0.0001" solref="{_f(2 * dt)} 1"/>',
        f'    <joint armature="{_f(servo.armature)}" damping="{_f(servo.damping)}"'
        + (f' frictionloss="{_f(servo.friction_nm)}"' if servo.realistic else "")
        + "/>",
        "  </default>",
        "  <visual>",
        '    <global offwidth="1280" offheight="720"/>',
        "  </visual>",
        "  <worldbody>",
        '    <light name="sun" pos="0.5 -1 3" dir="-0.2 0.3 -1"/>',
        '    <geom name="floor" type="plane" size="2 2 0.01" rgba="0.8 0.8 0.8 1"/>',
    ]
    rungs = scene.rung_heights_m()
    top = rungs[-1] + 0.1
    # The rails only show the ladder (they touch nothing): nominal, also in a perturbed world.
    for side, y in (("left", width), ("right", -width)):
        lines.append(
            f'    <geom name="rail_{side}" type="box" pos="{_vec(d + 0.02, y, top / 2)}" '
            f'size="{_vec(0.01, 0.015, top / 2)}" rgba="0.5 0.4 0.3 1"/>'
        )
    points, along = scene.rung_lines()
    for k, (p, u) in enumerate(zip(points, along, strict=True)):
        ends = _vec(*(p - width * u), *(p + width * u))
        lines.append(
            f'    <geom name="rung{k}" type="capsule" fromto="{ends}" '
            f'size="{_f(rung_r)}" conaffinity="1" rgba="0.6 0.6 0.65 1"/>'
        )
    lines += _robot(scene, sides, reach)
    lines.append("  </worldbody>")
    lines += _actuators(scene)
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"


def _inertial(mass: float, pos: tuple[float, float, float], radius: float) -> str:
    m = max(mass, 1e-6)
    i = m * radius * radius
    return f'<inertial pos="{_vec(*pos)}" mass="{_f(m)}" diaginertia="{_vec(i, i, i)}"/>'


def _robot(scene: Scene, sides: FloatArray, reach: float) -> list[str]:
    m = scene.model
    hook = scene.hook
    half_t = m.body_thickness_m / 2.0
    r_body = m.body_radius_m
    scale = 1.0 if scene.perturbation is None else scene.perturbation.mass_scale
    body_m = m.body_mass_kg * scale
    body_i = body_m * (3 * r_body * r_body + (2 * half_t) ** 2) / 12.0
    out = [
        f'    <body name="body" pos="{_vec(0.0, 0.0, scene.base_height_m)}">',
        '      <freejoint name="root"/>',
        f'      <inertial pos="0 0 0" mass="{_f(body_m)}" '
        f'diaginertia="{_vec(body_m * r_body * r_body / 2, body_i, body_i)}"/>',
        f'      <geom name="body" type="cylinder" fromto="{_vec(-half_t, 0, 0, half_t, 0, 0)}" '
        f'size="{_f(max(r_body, 0.03))}" rgba="0.2 0.3 0.6 1"/>',
        '      <site name="body" pos="0 0 0" size="0.005"/>',
    ]
    links = (m.coxa_m, m.femur_m, m.tibia_m)
    masses = tuple(mass * scale for mass in m.link_masses_kg)
    q_lo, q_hi = m.joint_min_rad, m.joint_max_rad
    hw = hook.half_width_m
    for i in range(N_LEGS):
        phi = m.mount_angles_rad[i]
        quat = _vec(math.cos(phi / 2), -math.sin(phi / 2), 0.0, 0.0)
        j1 = (0.0, r_body * math.sin(phi), r_body * math.cos(phi))
        ind = "      "
        out.append(f'{ind}<body name="leg{i}/coxa" pos="{_vec(*j1)}" quat="{quat}">')
        for k, (length, mass) in enumerate(zip(links, masses, strict=True)):
            pad = ind + "  " * (k + 1)
            name = ("coxa", "femur", "tibia")[k]
            if k:
                at = _vec(0, 0, links[k - 1])
                out.append(f'{pad[:-2]}<body name="leg{i}/{name}" pos="{at}">')
            axis = "-1 0 0" if k == 0 else "0 1 0"
            out.append(
                f'{pad}<joint name="leg{i}/j{k + 1}" type="hinge" axis="{axis}" '
                f'range="{_vec(q_lo[k], q_hi[k])}"/>'
            )
            # Servo links carry the next joint's servo near their far end; the tibia is uniform.
            com = 0.75 * length if k < 2 else 0.5 * length
            out.append(f"{pad}{_inertial(mass, (0.0, 0.0, com), 0.02)}")
            out.append(
                f'{pad}<geom name="leg{i}/{name}" type="capsule" '
                f'fromto="{_vec(0, 0, 0, 0, 0, length)}" size="0.008" rgba="0.85 0.85 0.9 1"/>'
            )
        pad = ind + "  " * 3
        l3 = m.tibia_m
        base_x = float(sides[i]) * reach
        tip_x = -float(sides[i]) * reach * hook.depth
        for part, (x, z) in (
            ("base", (base_x, l3)),
            ("near", (0.0, l3 - reach)),
            ("far", (0.0, l3 + reach)),
            ("near_tip", (tip_x, l3 - reach)),
            ("far_tip", (tip_x, l3 + reach)),
        ):
            out.append(
                f'{pad}<geom name="leg{i}/hook_{part}" type="capsule" '
                f'fromto="{_vec(x, -hw, z, x, hw, z)}" size="{_f(hook.rod_radius_m)}" '
                'contype="1" rgba="0.9 0.5 0.1 1"/>'
            )
        # The U is one solid piece: plates join the rods (the base to the roots, each prong's
        # root to its tip). Rods alone leave dips between them a rung sinks into (2 mm between
        # a prong's root and tip): a hook pressed there took that for its seat, and the tip
        # then caught the rung as the hook left.
        rod = hook.rod_radius_m
        plates = (
            ("base_plate", (base_x, l3), (rod, hw, reach)),
            ("near_plate", ((base_x + tip_x) / 2, l3 - reach), (abs(base_x - tip_x) / 2, hw, rod)),
            ("far_plate", ((base_x + tip_x) / 2, l3 + reach), (abs(base_x - tip_x) / 2, hw, rod)),
        )
        for part, (x, z), size in plates:
            out.append(
                f'{pad}<geom name="leg{i}/hook_{part}" type="box" pos="{_vec(x, 0.0, z)}" '
                f'size="{_vec(*size)}" contype="1" rgba="0.9 0.5 0.1 1"/>'
            )
        out.append(f'{pad}<site name="leg{i}/foot" pos="{_vec(0, 0, l3)}" size="0.004"/>')
        out += [f"{ind}    </body>", f"{ind}  </body>", f"{ind}</body>"]
    out.append("    </body>")
    return out


def _actuators(scene: Scene) -> list[str]:
    servo = scene.servo
    m = scene.model
    stall = servo.stall_torque_nm
    stiff = scene.stiffness()
    out = ["  <actuator>"]
    for i in range(N_LEGS):
        for k in range(N_JOINTS):
            name = f"leg{i}/j{k + 1}"
            if servo.realistic:
                out.append(
                    f'    <motor name="{name}" joint="{name}" ctrlrange="{_vec(-stall, stall)}"/>'
                )
            else:
                out.append(
                    f'    <position name="{name}" joint="{name}" kp="{_f(servo.kp * stiff[i, k])}" '
                    f'ctrlrange="{_vec(m.joint_min_rad[k], m.joint_max_rad[k])}" '
                    f'forcerange="{_vec(-stall, stall)}"/>'
                )
    out.append("  </actuator>")
    return out
