"""Tests of asterisk_logs.analysis: forces (1)-(4), Tables I/II, torques, lift, calibration."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from asterisk_logs.analysis import calibration
from asterisk_logs.analysis.forces import (
    PAPER_F1_DEG,
    PAPER_F2_DEG,
    horizontal_forces,
    ladder_forces,
)
from asterisk_logs.analysis.lift import lift_postures, lift_targets
from asterisk_logs.analysis.support import PAPER_TABLE_I, support_ranges
from asterisk_logs.analysis.torque import PAPER_TORQUE_KGFCM, lift_torques
from asterisk_logs.errors import AsteriskError
from asterisk_logs.geometry import LOWER_LEGS, UPPER_LEGS, RobotModel
from asterisk_logs.kinematics import kinematics
from asterisk_logs.units import GRAVITY_M_S2, KGF_CM_TO_NM

MG = 2.6 * GRAVITY_M_S2
ALPHAS = np.round(np.arange(0.9, 0.05, -0.1), 1)  # 0.9 ... 0.1

# ------------------------------------------------------------------ forces (paper III-D.1)


def test_paper_force_directions() -> None:
    f = ladder_forces(MG, 0.3, 0.1, ALPHAS)
    assert len(f.alpha) == 9
    assert [f.f1_deg.min(), f.f1_deg.max()] == pytest.approx([20.3, 73.3], abs=0.05)
    assert [f.f2_deg.min(), f.f2_deg.max()] == pytest.approx([-73.3, -20.3], abs=0.05)
    assert (f.f1_deg.min(), f.f1_deg.max()) == pytest.approx(PAPER_F1_DEG, abs=0.05)
    assert (f.f2_deg.min(), f.f2_deg.max()) == pytest.approx(PAPER_F2_DEG, abs=0.05)
    # alpha = 0.9 -> F1 steepest (20.3), F2 flattest (-73.3).
    assert f.f1_deg[0] == pytest.approx(20.3, abs=0.05)
    assert f.f2_deg[0] == pytest.approx(-73.3, abs=0.05)
    assert np.all(np.diff(f.f1_deg) > 0)


def test_force_balance_equations() -> None:
    f = ladder_forces(MG, 0.3, 0.1, ALPHAS)
    assert np.allclose(f.f_x1 + f.f_x2, 0.0)  # (1), signed: upper pulls, lower pushes
    assert np.all(f.f_x1 > 0)
    assert np.all(f.f_x2 < 0)
    assert np.allclose(f.f_z1 + f.f_z2, MG)  # (2)
    assert np.allclose(0.3 * f.f_x1, 0.1 * MG)  # (3)
    assert np.allclose(f.f_z1 * (1 - ALPHAS), f.f_z2 * ALPHAS)  # (4)
    assert horizontal_forces(MG, 0.3, 0.1) == pytest.approx((0.1 * MG / 0.3, -0.1 * MG / 0.3))


@pytest.mark.parametrize("alpha", [-0.01, 1.01, [0.5, 1.5]])
def test_alpha_outside_unit_interval_raises(alpha: float) -> None:
    with pytest.raises(AsteriskError, match="alpha"):
        ladder_forces(MG, 0.3, 0.1, alpha)


def test_alpha_bounds_accepted_and_bad_spacing_raises() -> None:
    f = ladder_forces(MG, 0.3, 0.1, [0.0, 1.0])
    assert f.f1_deg[0] == pytest.approx(90.0)
    assert f.f2_deg[1] == pytest.approx(-90.0)
    with pytest.raises(AsteriskError):
        ladder_forces(MG, 0.0, 0.1, 0.5)


@settings(max_examples=100, deadline=None)
@given(
    spacing=st.floats(min_value=0.05, max_value=1.0),
    d=st.floats(min_value=0.01, max_value=0.5),
    alpha=st.floats(min_value=0.01, max_value=0.99),
    mass=st.floats(min_value=0.1, max_value=50.0),
)
def test_force_angle_hand_formula(spacing: float, d: float, alpha: float, mass: float) -> None:
    f = ladder_forces(mass * GRAVITY_M_S2, spacing, d, alpha)
    ratio = d / spacing
    assert f.f1_deg[0] == pytest.approx(math.degrees(math.atan(ratio / alpha)), abs=1e-9)
    assert f.f2_deg[0] == pytest.approx(-math.degrees(math.atan(ratio / (1 - alpha))), abs=1e-9)


# ------------------------------------------------------------------ lift


@pytest.mark.parametrize("spacing", [0.25, 0.30, 0.34])
def test_lift_postures_reachable(model: RobotModel, spacing: float) -> None:
    m = model.with_ladder(rung_spacing_m=spacing)
    post = lift_postures(m, 121)
    assert post.all_reachable
    assert post.q.shape == (121, 6, 3)
    k = kinematics(m)
    assert np.max(np.abs(k.forward(post.q) - post.targets)) < 1e-9


def test_lift_targets_move_one_spacing(model: RobotModel) -> None:
    t = lift_targets(model, 11)
    spacing, h = model.ladder.rung_spacing_m, model.upper_rung_end_height_m
    assert np.allclose(t[..., 0], model.ladder.body_distance_m)  # on the rung plane x = d
    up, low = list(UPPER_LEGS), list(LOWER_LEGS)
    assert np.allclose(t[0, up, 2], h + spacing)
    assert np.allclose(t[-1, up, 2], h)
    assert np.allclose(t[0, low, 2], h)
    assert np.allclose(t[-1, low, 2], h - spacing)


def test_unreachable_lift_is_reported(model: RobotModel) -> None:
    assert not lift_postures(model.with_ladder(rung_spacing_m=0.6), 41).all_reachable


# ------------------------------------------------------------------ support (Tables I, II)


def test_table_i_at_300(model: RobotModel) -> None:
    r = support_ranges(model, both_sides=False, samples=121)
    (pu0, pu1), (pl0, pl1) = PAPER_TABLE_I[300]
    assert (pu0, pu1, pl0, pl1) == (2.3, 88.5, -86.7, -2.3)
    assert r["upper"].start_deg == pytest.approx(pu0, abs=5.0)
    assert r["upper"].end_deg == pytest.approx(pu1, abs=5.0)
    assert r["lower"].start_deg == pytest.approx(pl0, abs=5.0)
    assert r["lower"].end_deg == pytest.approx(pl1, abs=5.0)
    # The force directions of III-D.1 must be mostly supportable from a 300 mm step.
    assert r["upper"].start_deg < 20.3 < r["upper"].end_deg
    assert r["lower"].start_deg < -20.3 < r["lower"].end_deg


def test_upper_range_shrinks_as_spacing_grows(model: RobotModel) -> None:
    widths = [
        support_ranges(model.with_ladder(rung_spacing_m=s), False, 121)["upper"].width_deg
        for s in (0.25, 0.30, 0.34)
    ]
    assert widths[0] > widths[1] > widths[2] > 0


def test_alternate_hooking_supports_at_least_one_side(model: RobotModel) -> None:
    one = support_ranges(model, False, 121)
    both = support_ranges(model, True, 121)
    for group in ("upper", "lower"):
        assert both[group].width_deg >= one[group].width_deg


# ------------------------------------------------------------------ torque (paper III-D.2)


def test_torque_maxima_match_paper(model: RobotModel) -> None:
    t = lift_torques(model, np.array([0.9, 0.1]))
    assert t.reachable
    assert set(t.max_nm) == set(PAPER_TORQUE_KGFCM)
    for name, paper in PAPER_TORQUE_KGFCM.items():
        ours = t.max_nm[name] / KGF_CM_TO_NM
        assert ours == pytest.approx(paper, abs=2.5), name


def test_paper_torque_table_values() -> None:
    assert PAPER_TORQUE_KGFCM["mid_lower_J2"] == (19.1, 40.2)
    assert PAPER_TORQUE_KGFCM["upper_J2"] == (18.9, 8.4)


def test_mid_lower_j2_torque_grows_as_alpha_falls(model: RobotModel) -> None:
    t = lift_torques(model, ALPHAS, samples=121)
    mid = t.max_nm["mid_lower_J2"]
    assert np.all(np.diff(mid) > 0)  # ALPHAS runs 0.9 -> 0.1
    assert np.all(np.diff(t.max_nm["upper_J2"]) < 0)


def test_torque_is_jacobian_transpose_times_force(model: RobotModel) -> None:
    # Independent check at one posture: virtual work with a finite-difference Jacobian.
    samples = 21
    post = lift_postures(model, samples)
    k = kinematics(model)
    f = ladder_forces(model.weight_n, 0.3, 0.1, 0.5)
    f_lower = np.array([f.f_x2[0], 0.0, f.f_z2[0]])
    h = 1e-6
    taus = []
    for s in range(samples):
        q = post.q[s]
        tau = []
        for j in range(3):
            dq = np.zeros_like(q)
            dq[3, j] = h
            dp = (k.forward(q + dq)[3] - k.forward(q - dq)[3]) / (2 * h)
            tau.append(abs(float(dp @ f_lower)))
        taus.append(tau)
    expected = np.max(np.array(taus), axis=0)
    t = lift_torques(model, np.array([0.5]), samples)
    assert t.max_nm["mid_lower_J2"][0] == pytest.approx(expected[1], rel=1e-6)
    assert t.max_nm["mid_lower_J3"][0] == pytest.approx(expected[2], rel=1e-6)


# ------------------------------------------------------------------ calibration


@pytest.fixture(scope="module")
def fitted_residuals(model: RobotModel) -> list[calibration.Residual]:
    return calibration.residuals(model)


def test_residuals_cover_every_published_number(
    fitted_residuals: list[calibration.Residual],
) -> None:
    targets = [r.target for r in fitted_residuals]
    assert len(targets) == len(set(targets))
    assert sum(r.unit == "kgf*cm" for r in fitted_residuals) == 8
    assert sum(r.target.startswith("Table I ") for r in fitted_residuals) == 12
    assert sum(r.target.startswith("Table II ") for r in fitted_residuals) == 12
    assert "span" in targets
    for r in fitted_residuals:
        assert r.diff == pytest.approx(r.ours - r.paper, nan_ok=True)


def test_fitted_residuals_are_small(fitted_residuals: list[calibration.Residual]) -> None:
    torque = [r for r in fitted_residuals if r.unit == "kgf*cm"]
    table_i = [r for r in fitted_residuals if r.target.startswith("Table I ")]
    assert torque
    assert table_i
    for r in torque + table_i:
        assert r.fitted, r.target
        assert math.isfinite(r.ours), r.target
    for r in torque:
        assert abs(r.diff) <= 2.5, r
    for r in table_i:
        assert abs(r.diff) <= 8.0, r


def test_max_step(model: RobotModel) -> None:
    step = calibration.max_step_m(model)
    assert step >= 0.34
    # It is the bisection bound: reachable at the step, not 1 mm beyond.
    assert lift_postures(model.with_ladder(rung_spacing_m=step), 81).all_reachable
    assert not lift_postures(model.with_ladder(rung_spacing_m=step + 1e-3), 81).all_reachable
