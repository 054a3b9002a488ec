"""Invariants of the two controllers and their step methods."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from asterisk_logs.controllers import (
    ControllerState,
    ForceDistributionController,
    PreviousParams,
    ProposedParams,
    ThreeLegController,
    make_controller,
)
from asterisk_logs.errors import ParameterError
from tests.asterisk_logs.controller_cases import MODEL, NAMES, Q0, K, noisy_run, random_measurement


# ------------------------------------------------------------------ both controllers
@pytest.mark.parametrize("name", NAMES)
def test_zero_error_and_no_motion_leave_commands_unchanged(name: str) -> None:
    ctl = make_controller(name, MODEL)
    ctl.reset(Q0)
    for _ in range(5):
        q_cmd = ctl.step(Q0, 0.0)
        np.testing.assert_allclose(q_cmd, Q0, atol=1e-12)
        np.testing.assert_allclose(ctl.state.p_d, K.forward(Q0), atol=1e-12)
        assert np.all(ctl.state.reachable)


@pytest.mark.parametrize("name", NAMES)
def test_same_inputs_give_bit_identical_outputs(name: str) -> None:
    a = noisy_run(make_controller(name, MODEL), 60)
    b = noisy_run(make_controller(name, MODEL), 60)
    assert all(x.identical(y) for x, y in zip(a, b, strict=True))
    c = noisy_run(make_controller(name, MODEL), 60, seed=1)
    assert not all(x.identical(y) for x, y in zip(a, c, strict=True))


@pytest.mark.parametrize("name", NAMES)
def test_restore_continues_exactly(name: str) -> None:
    rng = np.random.default_rng(3)
    qs = Q0 + rng.normal(0.0, 0.003, (40, 6, 3))
    full = make_controller(name, MODEL)
    full.reset(Q0)
    states = []
    for q in qs:
        full.step(q, -0.001)
        states.append(full.state)
    resumed = make_controller(name, MODEL)
    resumed.restore(states[19], start=states[0])
    for i in range(20, 40):
        resumed.step(qs[i], -0.001)
        assert resumed.state.identical(states[i]), f"tick {i} differs"


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), d_move=st.floats(-0.005, 0.005))
def test_random_states_give_finite_commands_within_ranges(
    name: str, seed: int, d_move: float
) -> None:
    rng = np.random.default_rng(seed)
    ctl = make_controller(name, MODEL)
    ctl.reset(rng.uniform(K.q_min, K.q_max, (6, 3)))
    for _ in range(5):
        q = rng.uniform(K.q_min, K.q_max, (6, 3))
        q_cmd = ctl.step(q, d_move)
        assert np.all(np.isfinite(q_cmd))
        assert np.all((q_cmd >= K.q_min) & (q_cmd <= K.q_max))
        s = ctl.state
        for field in ControllerState.ARRAY_FIELDS:
            assert np.all(np.isfinite(np.asarray(getattr(s, field), dtype=float))), field


@pytest.mark.parametrize("name", NAMES)
def test_state_record_shapes_and_units(name: str) -> None:
    ctl = make_controller(name, MODEL)
    ctl.reset(Q0)
    ctl.step(Q0, -0.001)
    s = ctl.state
    assert s.p.shape == s.p_d.shape == s.e.shape == s.q_cmd.shape == (6, 3)
    assert s.E.shape == s.s_x.shape == s.s_z.shape == s.f_m.shape == (6,)
    assert s.s_d.shape == (6, 2) and s.p_ave.shape == (2, 2)
    assert s.f_x1 == pytest.approx(MODEL.weight_n * 0.1 / 0.3) and s.f_x2 == -s.f_x1
    assert s.d_move == -0.001 and s.tick == 0


# ---------------------------------------------------------------- proposed method
def test_support_flag_ramp_between_b2_and_b1() -> None:
    ctl = ForceDistributionController(MODEL, ProposedParams(b1=0.6, b2=0.2))
    s_dz = np.array([0.9, 0.6, 0.4, 0.2, 0.0, -0.5])
    s_d = np.stack((np.sqrt(1 - s_dz**2), s_dz), axis=-1)
    _, s_z = ctl.support_flags(s_d)
    np.testing.assert_allclose(s_z, [1.0, 1.0, 0.5, 0.0, 0.0, 0.0], atol=1e-12)


def test_s_x_follows_sign_of_the_rung_force() -> None:
    ctl = ForceDistributionController(MODEL)
    s_d = np.array([[0.5, 0.8], [-0.5, 0.8], [0.5, 0.8], [-0.5, 0.8], [0.6, 0.8], [-0.6, 0.8]])
    s_x, _ = ctl.support_flags(s_d)
    # upper legs (0, 1, 5) are pulled towards the ladder (+x), lower legs (2, 3, 4) pushed away
    np.testing.assert_array_equal(s_x, [1, 0, 0, 1, 0, 0])


def test_force_margin_is_eq5_and_zero_past_r() -> None:
    ctl = ForceDistributionController(MODEL)
    s_z = np.array([1.0, 0.5, 1.0, 0.0, 1.0, 1.0])
    e_x = np.array([0.0, 0.012, 0.016, 0.01, 0.02, 0.05])
    f_m = ctl.force_margin(s_z, e_x)
    r = 0.02
    np.testing.assert_allclose(
        f_m, [r, 0.5 * np.sqrt(r**2 - 0.012**2), np.sqrt(r**2 - 0.016**2), 0.0, 0.0, 0.0]
    )


def test_desired_errors_of_eq6_sum_to_e_zsum() -> None:
    rng = np.random.default_rng(7)
    ctl = ForceDistributionController(MODEL, ProposedParams(K1z=1.0))
    m = random_measurement(rng)
    s_z = np.array([0.0, 1.0, 0.3, 1.0, 0.0, 0.8])
    f_m = ctl.force_margin(s_z, m.e_x)
    e_zsum = ctl.load_sum(m.e_z, s_z)
    assert e_zsum == pytest.approx(m.e_z.sum())
    _, _, p_ave_z = ctl.average_positions(m, np.ones(6), s_z)
    p_dz = ctl.z_command(m, s_z, f_m, e_zsum, p_ave_z, 0.0)
    desired = p_dz - m.p_dz + m.e_z  # with K1z = 1 the new command sets this desired error
    support = s_z > 0
    assert desired[support].sum() == pytest.approx(e_zsum, abs=1e-15)
    np.testing.assert_allclose(desired[support], f_m[support] / f_m[support].sum() * e_zsum)


def test_non_supporting_legs_follow_eq7_and_eq9() -> None:
    rng = np.random.default_rng(11)
    p = ProposedParams(K2z=0.4, K3z=0.2, K2x=0.3, K3x=0.15)
    ctl = ForceDistributionController(MODEL, p)
    m = random_measurement(rng)
    s_z = np.array([0.0, 1.0, 0.0, 1.0, 0.5, 1.0])
    s_x = np.array([1.0, 0.0, 1.0, 1.0, 0.0, 1.0])
    f_m = ctl.force_margin(s_z, m.e_x)
    p_ave, p_ave_x, p_ave_z = ctl.average_positions(m, s_x, s_z)
    d_move = -0.001
    p_dz = ctl.z_command(m, s_z, f_m, ctl.load_sum(m.e_z, s_z), p_ave_z, d_move)
    p_dx = ctl.x_command(m, s_x, p_ave_x)
    upper_z = m.p_z[[1, 5]].mean()  # supporting upper legs (s_z > 0)
    lower_z = m.p_z[[3, 4]].mean()
    assert p_ave[0, 1] == pytest.approx(upper_z) and p_ave[1, 1] == pytest.approx(lower_z)
    for leg, ave in ((0, upper_z), (2, lower_z)):
        expect = m.p_dz[leg] + d_move + 0.4 * (0 - m.e_z[leg]) + 0.2 * (ave - m.p_z[leg])
        assert p_dz[leg] == pytest.approx(expect, abs=1e-15)
    ave_x_upper = m.p_x[[0, 5]].mean()
    ave_x_lower = m.p_x[[2, 3]].mean()
    for leg, ave in ((1, ave_x_upper), (4, ave_x_lower)):
        expect = m.p_dx[leg] + 0.3 * (0 - m.e_x[leg]) + 0.15 * (ave - m.p_x[leg])
        assert p_dx[leg] == pytest.approx(expect, abs=1e-15)
    for leg in (0, 2, 3, 5):  # s_x = 1: eq. (8) towards d
        expect = m.p_dx[leg] + 0.1 * (0.1 - m.p_x[leg])
        assert p_dx[leg] == pytest.approx(expect, abs=1e-15)


@pytest.mark.parametrize("x_limit", [1.0, 0.0])
def test_eq8_moves_a_command_no_farther_than_r_from_its_foot(x_limit: float) -> None:
    """x_limit (r read as the paper's maximum permissible foot error): a foot the rung holds
    30 mm short of d no longer winds its command up; an error already past r does not grow.
    0: eq. (8) as printed."""
    ctl = ForceDistributionController(MODEL, ProposedParams(x_limit=x_limit))
    m = random_measurement(np.random.default_rng(5))
    p_x = np.full(6, 0.07)  # 30 mm short of d = 100 mm: eq. (8) adds 3 mm per sample
    e_x = np.array([0.019, 0.025, -0.030, 0.0, 0.005, -0.001])
    m = dataclasses.replace(m, p_x=p_x, e_x=e_x, p_dx=p_x + e_x)
    p_dx = ctl.x_command(m, np.ones(6), np.zeros(6))
    printed = m.p_dx + 0.1 * (0.1 - p_x)
    if x_limit:
        bound = np.maximum(np.abs(e_x), 0.020)
        np.testing.assert_allclose(p_dx - p_x, np.clip(printed - p_x, -bound, bound), atol=1e-15)
        assert p_dx[0] - p_x[0] == pytest.approx(0.020) and p_dx[1] - p_x[1] == pytest.approx(0.025)
        assert p_dx[2] == pytest.approx(printed[2])  # back towards the foot: eq. (8) as is
    else:
        np.testing.assert_array_equal(p_dx, printed)
    with pytest.raises(ParameterError, match="x_limit"):
        ProposedParams(x_limit=0.5)


@pytest.mark.parametrize("d_ramp", [200.0, 0.0])
def test_eq8_aims_from_the_feet_at_the_start_to_d_over_d_ramp(d_ramp: float) -> None:
    """d_ramp: eq. (8)'s target goes from each foot's x at the start to d in d_ramp samples,
    then is d exactly; on one tick and on many at once. 0: d from the first sample."""
    ctl = ForceDistributionController(MODEL, ProposedParams(x_limit=0.0, d_ramp=d_ramp))
    m = random_measurement(np.random.default_rng(9))
    x0 = m.p_x - np.linspace(-0.012, 0.012, 6)
    d = MODEL.ladder.body_distance_m
    printed = m.p_dx + 0.1 * (d - m.p_x)
    for since in (0.0, 50.0, 199.0, 200.0, 1e9):
        p_dx = ctl.x_command(dataclasses.replace(m, p_x0=x0, since_reset=since), np.ones(6), m.p_x)
        frac = min(1.0, since / d_ramp) if d_ramp else 1.0
        aim = x0 + (d - x0) * frac
        np.testing.assert_allclose(p_dx, m.p_dx + 0.1 * (aim - m.p_x), rtol=0, atol=1e-15)
        if frac == 1.0:
            np.testing.assert_array_equal(p_dx, printed)
        else:
            assert np.abs(p_dx - printed).max() > 1e-7
    many = dataclasses.replace(
        m,
        **{k: np.stack([getattr(m, k)] * 3) for k in ("p_x", "p_y", "p_z", "e_x", "e_z", "p_dx")},
        p_dz=np.stack([m.p_dz] * 3),
        s_d=np.stack([m.s_d] * 3),
        p_x0=x0,
        since_reset=np.array([0.0, 100.0, 300.0]),
    )
    rows = ctl.x_command(many, np.ones((3, 6)), many.p_x)
    for row, since in zip(rows, (0.0, 100.0, 300.0), strict=True):
        one = ctl.x_command(dataclasses.replace(m, p_x0=x0, since_reset=since), np.ones(6), m.p_x)
        np.testing.assert_array_equal(row, one)
    for bad in (-1.0, math.inf):
        with pytest.raises(ParameterError, match="d_ramp"):
            ProposedParams(d_ramp=bad)


@pytest.mark.parametrize("x_follow", [1.0, 0.0])
def test_eq9_moves_a_horizontal_hook_with_the_supporting_legs(x_follow: float) -> None:
    """x_follow: a non-supporting foot whose U is horizontal (|s_dx| >= 0.5) aims at its x at
    the start moved by its group's supporting legs' mean displacement since; a vertical U's
    foot, and every foot with x_follow = 0, at the supporting legs' mean x (eq. (9))."""
    p = ProposedParams(K2x=0.3, K3x=0.15, x_follow=x_follow)
    ctl = ForceDistributionController(MODEL, p)
    m = random_measurement(np.random.default_rng(13))
    s_d = np.array([[0.2, 0.98], [0.2, 0.98], [1.0, 0.0], [-0.9, 0.44], [0.6, -0.8], [-0.4, 0.9]])
    x0 = m.p_x + np.array([0.004, -0.006, 0.009, -0.002, 0.003, 0.001])
    m = dataclasses.replace(m, s_d=s_d, p_x0=x0, since_reset=30.0)
    s_x = np.array([1.0, 0.0, 0.0, 1.0, 0.0, 1.0])  # upper: 0, 5 support x; lower: 3
    _, p_ave_x, _ = ctl.average_positions(m, s_x, np.ones(6))
    p_dx = ctl.x_command(m, s_x, p_ave_x)
    moved_lower = m.p_x[3] - x0[3]
    aims = {1: m.p_x[[0, 5]].mean(), 2: x0[2] + moved_lower, 4: x0[4] + moved_lower}
    if not x_follow:
        aims[2] = aims[4] = m.p_x[3]
    for leg, aim in aims.items():
        expect = m.p_dx[leg] + 0.3 * (0 - m.e_x[leg]) + 0.15 * (aim - m.p_x[leg])
        assert p_dx[leg] == pytest.approx(expect, abs=1e-15), leg
    with pytest.raises(ParameterError, match="x_follow"):
        ProposedParams(x_follow=0.5)


def test_a_controller_that_uses_its_start_is_not_restored_without_it() -> None:
    """Restoring the proposed controller mid-run needs the record of tick 0, even after a run
    of its own (never an earlier run's start); the previous method, and the proposed one with
    eqs. (8)/(9) as printed, do not."""
    states = noisy_run(ForceDistributionController(MODEL), 25)
    other = noisy_run(ForceDistributionController(MODEL), 25, seed=4)
    used = ForceDistributionController(MODEL)
    noisy_run(used, 10, seed=4)
    for ctl in (ForceDistributionController(MODEL), used):
        with pytest.raises(ValueError, match="start=the record of tick 0"):
            ctl.restore(states[19])
    with pytest.raises(ValueError, match="record of tick 5"):
        used.restore(states[19], start=states[5])
    used.restore(states[19], start=states[0])
    fresh = ForceDistributionController(MODEL)
    fresh.restore(states[19], start=states[0])
    q = Q0 + 0.002
    assert used.step(q, -0.001).tobytes() == fresh.step(q, -0.001).tobytes()
    ForceDistributionController(MODEL).restore(states[0])  # tick 0 is its own start
    assert not other[19].identical(states[19])
    printed = ForceDistributionController(MODEL, ProposedParams(d_ramp=0.0, x_follow=0.0))
    printed.restore(states[19])
    numpy_path = ForceDistributionController(MODEL, ProposedParams(d_ramp=0.0, x_follow=0.0))
    numpy_path.fused = False
    numpy_path.restore(states[19])
    np.testing.assert_array_equal(printed.step(q, -0.001), numpy_path.step(q, -0.001))
    ThreeLegController(MODEL).restore(states[19])


def test_forced_needs_the_start_and_matches_the_steps_across_the_ramp() -> None:
    """forced() (vectorised) over 400 recorded ticks, in eq. (8)'s ramp and past it, answers
    each tick as the step did; without a start (reset, no step) or since_reset it refuses."""
    rng = np.random.default_rng(21)
    qs = Q0 + rng.normal(0.0, 0.002, (400, 6, 3))
    d_move = np.where(np.arange(400) < 200, 0.0, -0.001)
    ctl = ForceDistributionController(MODEL)
    ctl.reset(qs[0])
    states = []
    for q, dm in zip(qs, d_move, strict=True):
        ctl.step(q, float(dm))
        states.append(ctl.state)
    p_d = np.array([s.p_d for s in states])
    z_ref = np.array([s.z_ref for s in states])
    args = (qs[1:], p_d[:-1], z_ref[:-1], d_move[1:])
    out = ctl.forced(*args, since_reset=np.arange(1.0, 400.0))
    np.testing.assert_allclose(out[:, 18:36].reshape(-1, 6, 3), p_d[1:], rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="since_reset"):
        ctl.forced(*args)
    ctl.reset(qs[0])
    with pytest.raises(ValueError, match="step tick 0"):
        ctl.forced(*args, since_reset=np.arange(1.0, 400.0))


def test_proposed_supporting_legs_at_the_start_of_the_lift() -> None:
    ctl = ForceDistributionController(MODEL)
    ctl.reset(Q0)
    ctl.step(Q0, 0.0)
    s_z = ctl.state.s_z
    assert s_z[0] == 0.0  # paper IV-D: leg 0 cannot carry weight at the start
    assert np.all(s_z[[1, 3, 5]] > 0)


# ---------------------------------------------------------------- previous method
@pytest.mark.parametrize("balance_load", [1.0, 0.0])
def test_previous_method_follows_eq10_and_eq11(balance_load: float) -> None:
    """Eq. (10) for leg 3; eq. (11) for legs 1, 5 with leg 3's load error e_z3 (the text's
    reading, previous-text) or its tracking error p̂_dz3 - p_z3 (as printed, the default)."""
    ctl = ThreeLegController(MODEL, PreviousParams(balance_load=balance_load, start_ramp=0.0))
    ctl.reset(Q0)
    rng = np.random.default_rng(5)
    q = Q0 + rng.normal(0, 0.003, Q0.shape)
    p_d0 = K.forward(Q0)
    ctl.step(q, -0.00118)
    s = ctl.state
    p = K.forward(q)
    p_hat = p_d0[3, 2] - 0.00118
    assert s.z_ref == pytest.approx(p_hat)
    track = p_hat - p[3, 2]
    assert s.p_d[3, 2] == pytest.approx(p_d0[3, 2] + 0.1 * track, abs=1e-14)
    ref = (p_d0[3, 2] - p[3, 2]) if balance_load else track
    for leg in (1, 5):
        expect = p_d0[leg, 2] + 0.1 * (1.2 * ref - (p_d0[leg, 2] - p[leg, 2]))
        assert s.p_d[leg, 2] == pytest.approx(expect, abs=1e-14)
    np.testing.assert_array_equal(s.s_z, [0, 1, 0, 1, 0, 1])


def test_previous_method_reading_is_validated() -> None:
    assert PreviousParams().balance_load == 0.0 and PreviousParams.legacy["balance_load"] == 0.0
    text = make_controller("previous-text", MODEL)
    assert isinstance(text, ThreeLegController) and text.p.balance_load
    assert type(text.params) is not PreviousParams
    with pytest.raises(ParameterError, match="balance_load"):
        make_controller("previous", MODEL, {"balance_load": "0.5"})
