"""Tests of asterisk_logs.kinematics: FK/IK round trip, Jacobian, foot directions, reachability."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from asterisk_logs.analysis.lift import lift_targets
from asterisk_logs.errors import UnreachableError
from asterisk_logs.geometry import N_LEGS, RobotModel
from asterisk_logs.kinematics import Kinematics, kinematics, side_angle_deg

SETTINGS = settings(max_examples=60, deadline=None)
#: Keep random postures this far inside the joint ranges (limits: see the round-trip test on them).
MARGIN_RAD = 1e-9
Q3_MIN_RAD = 0.05

unit_arrays = hnp.arrays(np.float64, (N_LEGS, 3), elements=st.floats(min_value=0.0, max_value=1.0))


def _scale(kin: Kinematics, u: np.ndarray, *, elbow_branch: bool) -> np.ndarray:
    """Map u in [0, 1]^(6, 3) to joint angles inside the joint ranges."""
    lo = kin.q_min + MARGIN_RAD
    hi = kin.q_max - MARGIN_RAD
    if elbow_branch:
        assert kin.elbow == 1.0
        lo = lo.copy()
        lo[2] = Q3_MIN_RAD
    return lo + u * (hi - lo)


def _along_leg(kin: Kinematics, q: np.ndarray) -> np.ndarray:
    """a = coxa + femur cos q2 + tibia cos(q2 + q3): the foot's distance from J1 along u(psi)."""
    return kin.l1 + kin.l2 * np.cos(q[..., 1]) + kin.l3 * np.cos(q[..., 1] + q[..., 2])


def test_default_elbow_is_positive(kin: Kinematics) -> None:
    # The branch constraint in test_ik_inverts_fk assumes it.
    assert kin.elbow == 1.0


# ------------------------------------------------------------------ forward / inverse


def test_forward_stretched_leg(kin: Kinematics, model: RobotModel) -> None:
    q = np.zeros((N_LEGS, 3))
    p = kin.forward(q)
    phi = np.asarray(model.mount_angles_rad)
    assert np.allclose(p[:, 0], 0.0)
    assert np.allclose(p[:, 1], model.reach_m * np.sin(phi))
    assert np.allclose(p[:, 2], model.reach_m * np.cos(phi))
    # q2 = +90 deg lifts the whole femur + tibia towards the ladder (+x).
    q[:, 1] = math.pi / 2
    p = kin.forward(q)
    assert np.allclose(p[:, 0], model.femur_m + model.tibia_m)


@SETTINGS
@given(u=unit_arrays)
def test_ik_inverts_fk(kin: Kinematics, u: np.ndarray) -> None:
    q = _scale(kin, u, elbow_branch=True)
    assume(np.all(np.abs(_along_leg(kin, q)) > 1e-3))  # away from the J1 axis
    p = kin.forward(q)
    sol = kin.inverse(p, q1_ref=q[..., 0])
    assert np.max(np.abs(kin.forward(sol.q) - p)) < 1e-9
    assert sol.reachable.all()
    assert np.all(sol.excess_m == 0.0)
    assert np.allclose(sol.q, q, atol=1e-7)


def test_joint_limit_posture_round_trips_as_reachable(kin: Kinematics) -> None:
    # A posture exactly on the joint limits (closed ranges, see within_limits) must be
    # reported reachable by IK(FK(q)).
    q = np.tile(kin.q_max, (N_LEGS, 1))
    assert kin.within_limits(q).all()
    sol = kin.inverse(kin.forward(q), q1_ref=q[:, 0])
    assert np.max(np.abs(kin.forward(sol.q) - kin.forward(q))) < 1e-9
    assert sol.reachable.all()


@SETTINGS
@given(p=hnp.arrays(np.float64, (N_LEGS, 3), elements=st.floats(min_value=-0.6, max_value=0.6)))
def test_ik_result_is_always_valid_and_honest(kin: Kinematics, p: np.ndarray) -> None:
    sol = kin.inverse(p)
    assert np.all(np.isfinite(sol.q))
    assert kin.within_limits(sol.q).all()
    assert np.all(sol.excess_m >= 0.0)
    assert np.all((sol.excess_m > 0.0) <= ~sol.in_reach)
    reached = sol.reachable
    err = np.linalg.norm(kin.forward(sol.q) - p, axis=-1)
    assert np.all(err[reached] < 1e-9)


def test_leading_dimensions(kin: Kinematics) -> None:
    rng = np.random.default_rng(1)
    u = rng.uniform(size=(4, 5, N_LEGS, 3))
    q = kin.q_min + u * (kin.q_max - kin.q_min)
    p = kin.forward(q)
    jac = kin.jacobian(q)
    assert p.shape == (4, 5, N_LEGS, 3)
    assert jac.shape == (4, 5, N_LEGS, 3, 3)
    sol = kin.inverse(p, q1_ref=q[..., 0])
    assert sol.q.shape == (4, 5, N_LEGS, 3)
    assert sol.reachable.shape == (4, 5, N_LEGS)
    for i in range(4):
        for j in range(5):
            assert np.array_equal(p[i, j], kin.forward(q[i, j]))
            assert np.array_equal(jac[i, j], kin.jacobian(q[i, j]))
            one = kin.inverse(p[i, j], q1_ref=q[i, j, :, 0])
            assert np.array_equal(sol.q[i, j], one.q)


# ------------------------------------------------------------------ Jacobian


@SETTINGS
@given(u=unit_arrays)
def test_jacobian_matches_finite_differences(kin: Kinematics, u: np.ndarray) -> None:
    q = _scale(kin, u, elbow_branch=False)
    jac = kin.jacobian(q)
    h = 1e-6
    for j in range(3):
        dq = np.zeros_like(q)
        dq[:, j] = h
        fd = (kin.forward(q + dq) - kin.forward(q - dq)) / (2 * h)
        assert np.allclose(jac[..., j], fd, atol=1e-6), f"column J{j + 1}"


# ------------------------------------------------------------------ foot directions


@SETTINGS
@given(u=unit_arrays)
def test_foot_direction_is_unit_tibia_direction(kin: Kinematics, u: np.ndarray) -> None:
    q = _scale(kin, u, elbow_branch=False)
    f = kin.foot_direction(q)
    joints = kin.joint_positions(q)
    assert joints.shape == (N_LEGS, 4, 3)
    assert np.allclose(joints[:, 3], kin.forward(q), atol=1e-12)
    assert np.allclose(np.linalg.norm(f, axis=-1), 1.0, atol=1e-12)
    assert np.allclose(f, (joints[:, 2] - joints[:, 3]) / kin.l3, atol=1e-12)
    # Link lengths between consecutive joints.
    links = np.linalg.norm(np.diff(joints, axis=-2), axis=-1)
    assert np.allclose(links, [kin.l1, kin.l2, kin.l3], atol=1e-12)


@SETTINGS
@given(u=unit_arrays)
def test_supporting_direction(kin: Kinematics, model: RobotModel, u: np.ndarray) -> None:
    q = _scale(kin, u, elbow_branch=False)
    f = kin.foot_direction(q)
    fxz = f[..., [0, 2]]
    assume(np.all(np.linalg.norm(fxz, axis=-1) > 1e-3))
    s = kin.supporting_direction(q)
    assert s.shape == (N_LEGS, 2)
    assert np.allclose(np.linalg.norm(s, axis=-1), 1.0, atol=1e-12)
    assert np.allclose(np.sum(s * fxz, axis=-1), 0.0, atol=1e-12)
    # Hook side +1 turns the foot direction 90 deg clockwise in the side view (x right, z up):
    # the 2-D cross product f x s is then negative.
    sides = np.asarray(model.hook_sides, dtype=float)
    cross = fxz[:, 0] * s[:, 1] - fxz[:, 1] * s[:, 0]
    assert np.all(np.sign(cross) == -sides)
    turned = side_angle_deg(s[:, 0], s[:, 1]) - side_angle_deg(fxz[:, 0], fxz[:, 1])
    assert np.allclose((turned - 90.0 * sides + 180.0) % 360.0 - 180.0, 0.0, atol=1e-9)
    # Same posture, every hook on side +1: the legs with side -1 flip, the others do not.
    plus = kinematics(model.replace(hook_sides=(1,) * N_LEGS)).supporting_direction(q)
    assert np.allclose(plus * sides[:, None], s, atol=1e-12)
    assert set(sides) == {-1.0, 1.0}  # so the flip above was exercised


# ------------------------------------------------------------------ unreachable targets


def _ladder_q(kin: Kinematics) -> np.ndarray:
    q = np.zeros((N_LEGS, 3))
    q[:, 0] = kin.q1_ref
    q[:, 1] = 0.6
    q[:, 2] = 1.0
    return q


def test_reachable_solution_does_not_raise(kin: Kinematics) -> None:
    q = _ladder_q(kin)
    sol = kin.inverse(kin.forward(q))
    assert sol.reachable.all()
    sol.raise_if_unreachable()


def test_target_out_of_reach(kin: Kinematics, model: RobotModel) -> None:
    p = kin.forward(_ladder_q(kin))
    phi = np.asarray(model.mount_angles_rad)
    p[2] = (0.3, 1.0 * np.sin(phi[2]), 1.0 * np.cos(phi[2]))  # about 1 m from the body
    sol = kin.inverse(p)
    assert not sol.in_reach[2]
    assert not sol.reachable[2]
    assert sol.in_reach[[0, 1, 3, 4, 5]].all()
    assert np.all(np.isfinite(sol.q))
    assert kin.within_limits(sol.q).all()
    assert sol.excess_m[2] > 0.5
    j2 = kin.joint_positions(sol.q)[2, 1]
    expected_excess = np.linalg.norm(p[2] - j2) - (kin.l2 + kin.l3)
    assert sol.excess_m[2] == pytest.approx(expected_excess, abs=1e-9)
    assert np.all(sol.excess_m[[0, 1, 3, 4, 5]] == 0.0)
    with pytest.raises(UnreachableError, match="leg 2 is out of reach"):
        sol.raise_if_unreachable()


def test_target_outside_joint_range_is_clamped(kin: Kinematics, model: RobotModel) -> None:
    # Leg 0 (J1 on +z) aimed at azimuth 120 deg: in reach, but q1 = 120 deg > J1 maximum.
    q = _ladder_q(kin)
    p = kin.forward(q)
    psi = math.radians(120.0)
    j1 = np.array([0.0, kin.j1_y[0], kin.j1_z[0]])
    p[0] = j1 + (kin.l1 + 0.15) * np.array([0.0, math.sin(psi), math.cos(psi)])
    p[0, 0] = 0.05
    ref = q[:, 0].copy()
    ref[0] = psi
    sol = kin.inverse(p, q1_ref=ref)
    assert sol.in_reach[0]
    assert not sol.in_range[0]
    assert not sol.reachable[0]
    assert sol.in_range[1:].all()
    assert sol.q[0, 0] == pytest.approx(kin.q_max[0])
    assert kin.within_limits(sol.q).all()
    assert sol.excess_m[0] == 0.0
    with pytest.raises(UnreachableError, match="outside the joint ranges"):
        sol.raise_if_unreachable()


def test_clamp_and_within_limits(kin: Kinematics) -> None:
    q = np.full((N_LEGS, 3), 10.0)
    assert not kin.within_limits(q).any()
    assert np.array_equal(kin.clamp(q), np.tile(kin.q_max, (N_LEGS, 1)))
    assert kin.within_limits(kin.clamp(-q)).all()


# ------------------------------------------------------------------ continuity


def test_ik_is_continuous_along_the_lift(model: RobotModel, kin: Kinematics) -> None:
    steps = []
    for samples in (301, 601):
        targets = lift_targets(model, samples)
        sol = kin.inverse(targets)
        assert sol.reachable.all()
        assert np.max(np.abs(kin.forward(sol.q) - targets)) < 1e-9
        steps.append(np.max(np.abs(np.diff(sol.q, axis=0))))
    # 1 mm of travel per sample: a branch jump would be ~pi; the largest step (leg 0 near
    # the end of the lift, close to stretched) is ~0.075 rad.
    assert steps[0] < 0.1
    # Continuous: halving the spacing of the targets roughly halves the largest step
    # (a jump would not shrink).
    assert steps[1] < 0.6 * steps[0]


# ------------------------------------------------------------------ planar (J1 held)


@SETTINGS
@given(u=unit_arrays, shift=hnp.arrays(np.float64, N_LEGS, elements=st.floats(-0.01, 0.01)))
def test_planar_ik_holds_j1_and_reaches_the_target_in_its_plane(
    kin: Kinematics, u: np.ndarray, shift: np.ndarray
) -> None:
    """J1 stays at the reference; a target moved out of the leg plane (along its normal) is
    reached at its projection: the same x and the same distance along u(psi) from J1."""
    q = _scale(kin, u, elbow_branch=True)
    p = kin.forward(q)
    psi = kin.phi + q[:, 0]
    normal = np.column_stack((np.zeros(N_LEGS), np.cos(psi), -np.sin(psi)))
    sol = kin.inverse(p + shift[:, None] * normal, q1_ref=q[:, 0], planar=True)
    assert np.array_equal(sol.q[:, 0], q[:, 0])
    assert np.max(np.abs(kin.forward(sol.q) - p)) < 1e-9
    assert sol.reachable.all()
    # The float path of one tick gives the same angles.
    flat, ok = kin.tick.inverse(
        (p + shift[:, None] * normal).ravel().tolist(), q[:, 0].tolist(), True
    )
    assert np.allclose(np.reshape(flat, (N_LEGS, 3)), sol.q, atol=1e-12, rtol=0.0)
    assert ok == sol.reachable.astype(float).tolist()


def test_a_foot_passing_beside_the_j1_axis_turns_j1_only_in_free_ik(kin: Kinematics) -> None:
    """Leg 0 in a lift: its foot goes down past its J1's height (the rung passes the body
    centre). 4 mm beside the J1 axis the free IK turns J1 by tens of degrees to follow the
    foot's y; held, J1 does not move and the foot stays in its plane."""
    z = np.linspace(kin.j1_z[0] + 0.03, kin.j1_z[0] - 0.03, 61)
    targets = np.zeros((len(z), N_LEGS, 3))
    targets[..., 0] = 0.1
    targets[..., 1] = kin.j1_y + np.array([0.004, 0, 0, 0, 0, 0])
    targets[..., 2] = kin.j1_z[None, :] + 0.2 * np.where(np.arange(N_LEGS) < 3, 1.0, -1.0)
    targets[:, 0, 2] = z
    free = kin.inverse(targets, q1_ref=np.broadcast_to(kin.q1_ref, (len(z), N_LEGS)))
    held = kin.inverse(targets, np.broadcast_to(kin.q1_ref, (len(z), N_LEGS)), planar=True)
    assert np.ptp(free.q[:, 0, 0]) > math.radians(60)
    assert np.ptp(held.q[:, 0, 0]) == 0.0
    assert np.allclose(kin.forward(held.q)[:, 0, 1], kin.j1_y[0])
