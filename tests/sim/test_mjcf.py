"""The generated MJCF: compiles, follows the geometry file, names everything, collides sparingly."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from asterisk_logs.errors import ParameterError
from asterisk_logs.gait.params import GaitParams
from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import kinematics
from sim.mjcf import HOOK_PARTS, HookShape, Scene, hook_closed_sides, to_mjcf
from sim.servo import ServoModel


def _compile(model: RobotModel, **scene: object) -> tuple[mujoco.MjModel, Scene]:
    sc = Scene(model, ServoModel(model.stall_torque_nm), **scene)  # type: ignore[arg-type]
    return mujoco.MjModel.from_xml_string(to_mjcf(sc)), sc


@pytest.mark.parametrize(
    "change",
    [{}, {"femur_m": 0.125, "tibia_m": 0.115}, {"body_radius_m": 0.08, "coxa_m": 0.13}],
    ids=["default", "longer femur", "wider body"],
)
def test_sites_follow_the_kinematics_of_the_geometry(model: RobotModel, change: dict) -> None:
    """A changed dimension changes the simulated robot: its feet are where FK puts them."""
    m = model.replace(**change)
    mj, _ = _compile(m)
    data = mujoco.MjData(mj)
    k = kinematics(m)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(k.q_min, k.q_max, (6, 3))
        for i in range(6):
            for j in range(3):
                data.qpos[mj.joint(f"leg{i}/j{j + 1}").qposadr[0]] = q[i, j]
        mujoco.mj_kinematics(mj, data)
        body = data.body("body").xpos
        feet = np.array([data.site(f"leg{i}/foot").xpos - body for i in range(6)])
        np.testing.assert_allclose(feet, k.forward(q), atol=1e-9)


def test_mass_and_joint_ranges(model: RobotModel) -> None:
    mj, _ = _compile(model)
    assert mj.body_subtreemass[mj.body("body").id] == pytest.approx(model.mass_kg, rel=1e-9)
    rng = mj.jnt_range[mj.joint("leg3/j2").id]
    np.testing.assert_allclose(rng, [model.joint_min_rad[1], model.joint_max_rad[1]])
    assert mj.nu == 18
    assert mj.actuator("leg0/j1").forcerange[1] == pytest.approx(model.stall_torque_nm)


def test_every_element_is_named_and_only_hooks_touch_rungs(model: RobotModel) -> None:
    mj, sc = _compile(model, n_rungs=5)
    for kind, n in (("geom", mj.ngeom), ("body", mj.nbody), ("joint", mj.njnt)):
        for i in range(n):
            name = mujoco.mj_id2name(mj, getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}"), i)
            assert name or (kind == "body" and i == 0), f"{kind} {i} has no name"
    pairs = set()
    for a in range(mj.ngeom):
        for b in range(a + 1, mj.ngeom):
            if (mj.geom_contype[a] & mj.geom_conaffinity[b]) or (
                mj.geom_contype[b] & mj.geom_conaffinity[a]
            ):
                pairs.add(tuple(sorted((mj.geom(a).name, mj.geom(b).name))))
    assert pairs, "nothing collides"
    for a, b in pairs:
        names = {a.split("/")[-1].split("_")[0], b.split("/")[-1].split("_")[0]}
        assert any(n.startswith("rung") for n in (a, b)) and "hook" in names, (a, b)
    assert len({p for p in pairs}) == 6 * len(HOOK_PARTS) * 5  # 6 hooks x 8 parts x 5 rungs
    assert len(sc.rung_heights_m()) == 5


def test_neighbouring_hooks_close_on_opposite_sides(model: RobotModel) -> None:
    """The paper's pinching (III-B): on each rung, the mid leg's hook closes on the opposite side
    of the rung from its two neighbours' hooks (closed sides more than 90 deg apart); each
    hook's closed side is its supporting direction s_d."""
    mj, sc = _compile(model)
    data = mujoco.MjData(mj)
    q = sc.start_posture()
    for i in range(6):
        for j in range(3):
            data.qpos[mj.joint(f"leg{i}/j{j + 1}").qposadr[0]] = q[i, j]
    mujoco.mj_kinematics(mj, data)
    offset = np.array(
        [data.geom(f"leg{i}/hook_base").xpos - data.site(f"leg{i}/foot").xpos for i in range(6)]
    )
    closed = offset[:, [0, 2]] / np.linalg.norm(offset[:, [0, 2]], axis=1, keepdims=True)
    np.testing.assert_allclose(closed, kinematics(model).supporting_direction(q), atol=1e-9)
    for mid, a, b in ((0, 1, 5), (3, 2, 4)):
        assert closed[mid] @ closed[a] < 0 and closed[mid] @ closed[b] < 0
    assert np.all(hook_closed_sides(model, q) != 0)


def test_bad_scene_is_refused(model: RobotModel) -> None:
    with pytest.raises(ParameterError, match="divisor"):
        Scene(model, ServoModel(model.stall_torque_nm), substeps=7)
    with pytest.raises(ParameterError, match="rung above"):
        Scene(model, ServoModel(model.stall_torque_nm), n_rungs=2, lower_rung=1)


@pytest.mark.parametrize("prong", ["near", "far"])
def test_a_rung_cannot_sink_between_a_prongs_root_and_tip(model: RobotModel, prong: str) -> None:
    """The U is one piece: a rung resting on the outside of a prong, half-way between its
    rounded root and tip, stands off it by the rod and the rung radius; rods alone let it sink
    2 mm into the dip between them, where a hook mistook it for its seat."""
    mj, sc = _compile(model)
    data = mujoco.MjData(mj)
    mujoco.mj_forward(mj, data)
    root = data.geom(f"leg0/hook_{prong}").xpos.copy()
    tip = data.geom(f"leg0/hook_{prong}_tip").xpos.copy()
    centre = data.site("leg0/foot").xpos
    mid = 0.5 * (root + tip)
    out = mid - centre
    out -= (out @ (tip - root)) / ((tip - root) @ (tip - root)) * (tip - root)
    out /= np.linalg.norm(out)
    rung = mj.geom("rung0").id
    touching = sc.hook.rod_radius_m + 0.5 * model.ladder.rung_diameter_m
    parts = [mj.geom(f"leg0/hook_{p}").id for p in HOOK_PARTS]

    def clearance(sink_m: float) -> float:
        mj.geom_pos[rung] = mid + (touching - sink_m) * out
        mujoco.mj_forward(mj, data)
        return min(mujoco.mj_geomDistance(mj, data, rung, g, 0.1, None) for g in parts)

    assert clearance(0.0) == pytest.approx(0.0, abs=1e-6)
    assert clearance(0.001) < -0.0009  # it would have to pass through the prong


@pytest.mark.parametrize("turn_deg", [0.0, 6.5])
def test_the_approach_steps_are_finer_than_the_band_the_rung_enters_the_u_from(
    turn_deg: float,
) -> None:
    """A rung enters the U from positions across it within the U's play, less what a turn
    against the rung takes at the U's ends (6.5 deg: leg 5 in the seeded worlds, truth); the
    gait's tries aside step less than that band (docs/gait.md#moving-a-leg, approach)."""
    hook, g = HookShape(), GaitParams()
    band = 2.0 * (hook.gap_m - hook.half_width_m * math.sin(math.radians(turn_deg)))
    assert g.search_step < band
    assert g.hook_play == hook.gap_m
    # The tries reach as far aside as before the finer step: +-24 mm.
    assert (g.tries - 1) // 2 * g.search_step >= 0.024
