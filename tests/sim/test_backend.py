"""The simulation backend: statics of the hanging robot, determinism, servo modes, the protocol."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from asterisk_logs.analysis.forces import horizontal_forces
from asterisk_logs.backend import Backend, Compliance
from asterisk_logs.geometry import UPPER_LEGS, RobotModel
from sim.backend import SimBackend
from sim.experiment import in_u, rung_offsets
from sim.mjcf import Scene
from sim.servo import RAD_PER_COUNT, ServoModel


def _backend(model: RobotModel, realistic: bool = False) -> SimBackend:
    return SimBackend(Scene(model, ServoModel(model.stall_torque_nm, realistic=realistic)))


def _hang(b: SimBackend, seconds: float) -> None:
    q0 = b.read().q
    for _ in range(round(seconds / 0.0176)):
        b.write(q0)
        b.wait_period()


def test_is_a_backend_with_exact_integer_time(model: RobotModel) -> None:
    b = _backend(model)
    assert isinstance(b, Backend)
    assert b.scene.timestep_ns * b.scene.substeps == b.period_ns == 17_600_000
    assert b.model.opt.timestep == pytest.approx(0.0022)
    for _ in range(3):
        b.wait_period()
    assert b.read().t_ns == 3 * 17_600_000
    assert b.data.time == pytest.approx(3 * 0.0176)


def test_hanging_at_rest_carries_the_weight_and_the_couple_of_eq3(model: RobotModel) -> None:
    """Vertical hook forces sum to Mg within 2 %; the upper rung's horizontal pull is eq. (3)
    with d measured from the rungs to the simulated centre of mass."""
    b = _backend(model)
    _hang(b, 3.0)
    truth = b.truth()
    weight = model.weight_n
    assert truth.foot_force[:, 2].sum() == pytest.approx(weight, rel=0.02)
    assert abs(truth.foot_force[:, 0].sum()) < 0.02 * weight  # eq. (1)
    upper = list(UPPER_LEGS)
    f_x1 = truth.foot_force[upper, 0].sum()
    com_x = b.data.subtree_com[b.model.body("body").id][0]
    d_com = model.ladder.body_distance_m - com_x
    rung_z = b.scene.rung_heights_m()
    spacing = rung_z[b.scene.lower_rung + 1] - rung_z[b.scene.lower_rung]
    expected, _ = horizontal_forces(weight, spacing, d_com)
    assert f_x1 == pytest.approx(expected, rel=0.05)
    assert f_x1 > 0  # the upper rung pulls the robot towards the ladder
    assert set(truth.hook_rung[upper]) <= {b.scene.lower_rung + 1, -1}
    assert np.degrees(truth.tilt_rad) < 10


def test_two_runs_are_bit_identical(model: RobotModel) -> None:
    runs = []
    for _ in range(2):
        b = _backend(model, realistic=True)
        q = b.read().q
        for k in range(60):
            b.write(q + 0.002 * np.sin(0.1 * k))
            b.wait_period()
        runs.append((b.data.qpos.copy(), b.data.qvel.copy(), b.read().effort))
    for a, c in zip(runs[0], runs[1], strict=True):
        assert a.tobytes() == c.tobytes()


def test_realistic_servos_report_whole_counts_and_have_a_dead_band(model: RobotModel) -> None:
    b = _backend(model, realistic=True)
    _hang(b, 0.5)
    q = b.read().q
    counts = q / RAD_PER_COUNT
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    servo = ServoModel(3.7, Compliance(margin=2, slope=32, punch=0))
    goal = np.zeros(4)
    seen = np.array([1.5, -2.0, 3.0, -40.0]) * RAD_PER_COUNT
    tau = servo.torque(goal, seen)
    assert tau[0] == 0.0 and tau[1] == 0.0  # inside the margin
    assert tau[2] == pytest.approx(-3.7 / 32)  # one count past it, pushing back
    assert tau[3] == pytest.approx(3.7)  # saturated at the stall torque
    assert b.model.dof_frictionloss[b._vadr].min() > 0


def test_compliance_slope_sets_the_spring(model: RobotModel) -> None:
    b = _backend(model)
    kp32 = b.model.actuator_gainprm[0, 0]
    assert kp32 == pytest.approx(3.7 / (32 * RAD_PER_COUNT))
    b.set_compliance(Compliance(slope=64))
    assert b.model.actuator_gainprm[0, 0] == pytest.approx(kp32 / 2)
    assert b.model.actuator_biasprm[0, 1] == pytest.approx(-kp32 / 2)


def test_commands_are_clamped_and_checked(model: RobotModel) -> None:
    b = _backend(model)
    q = b.read().q.copy()
    q[0, 1] = 10.0
    b.write(q)
    assert b.data.ctrl[b.model.actuator("leg0/j2").id] == pytest.approx(model.joint_max_rad[1])
    q[0, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        b.write(q)
    with pytest.raises(ValueError, match="18"):
        b.write(np.zeros(5))


def test_truth_reports_no_contacts_in_free_fall(model: RobotModel) -> None:
    b = _backend(model)
    b.data.qpos[2] -= 0.5  # drop the robot below the ladder's rungs
    mujoco.mj_forward(b.model, b.data)
    truth = b.truth()
    assert np.all(truth.hook_rung == -1) and not truth.foot_force.any()


def test_truth_locates_each_rung_in_its_hook(model: RobotModel) -> None:
    """Hanging in the start posture, every hook holds the rung it starts on inside its U: across
    it within the U's play (plus contact penetration) of its centre, along it between the base
    (loaded hooks) and the mouth (the unloaded 0, 2, 4); the offsets follow the body."""
    b = _backend(model)
    _hang(b, 0.5)
    offset, nearest = rung_offsets(b.scene, b.truth())
    lower = b.scene.lower_rung
    expected = [lower + 1 if leg in UPPER_LEGS else lower for leg in range(6)]
    assert nearest.tolist() == expected
    along, across = offset.T
    gap, tol = b.scene.hook.gap_m, 0.0015
    loaded = [1, 3, 5]
    assert np.all(np.abs(across[loaded]) <= gap + tol), across
    assert np.all(along[loaded] == pytest.approx(gap, abs=tol)), along  # pressed on the base
    assert np.all(np.abs(across) < 0.006), across  # in the channel: a prong's axis is 11.85 mm
    assert np.all((along <= gap + tol) & (along > -0.0085)), along  # base to mouth
    assert in_u(b.scene, offset).all()
    b.data.qpos[2] += 0.03  # the body 30 mm up: every rung now lies below its hook's U
    mujoco.mj_forward(b.model, b.data)
    lifted = rung_offsets(b.scene, b.truth())[0]
    moved = np.hypot(*(lifted - offset).T)
    assert moved == pytest.approx(np.full(6, 0.03), abs=1e-4)
    assert not in_u(b.scene, lifted).any()


def test_in_u_tells_a_seated_hook_from_one_beside_its_rung(model: RobotModel) -> None:
    """Along the U towards its base, across it [m]: seated on the base, loose in the play, at
    the mouth; a prong's outside resting on the rung (21 mm across); past the tips."""
    scene = Scene(model, ServoModel(model.stall_torque_nm))
    offsets = np.array(
        [[0.0025, 0.0], [0.0, 0.0025], [-0.011, 0.001], [0.0, 0.021], [0.0, -0.021], [-0.02, 0]]
    )
    assert in_u(scene, offsets).tolist() == [True, True, True, False, False, False]
