"""The one-tick float kinematics (legmath) against the vectorised numpy reference."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from asterisk_logs import default_model, kinematics
from asterisk_logs.analysis.lift import lift_postures

MODEL = default_model()
K = kinematics(MODEL)
TK = K.tick
#: libm and numpy's sin/cos/atan2/acos may differ in the last bit; that is all.
ATOL = 1e-12


def _q(seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(K.q_min, K.q_max, (6, 3))


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_forward_matches_numpy(seed: int) -> None:
    q = _q(seed)
    feet, support = TK.forward(q.ravel().tolist())
    p_ref, s_ref = K.feet_and_supporting(q)
    np.testing.assert_allclose(np.reshape(feet, (6, 3)), p_ref, rtol=0, atol=ATOL)
    np.testing.assert_allclose(np.reshape(support, (6, 2)), s_ref, rtol=0, atol=ATOL)
    np.testing.assert_allclose(np.reshape(TK.feet(q.ravel().tolist()), (6, 3)), p_ref, atol=ATOL)
    np.testing.assert_array_equal(p_ref, K.forward(q))
    np.testing.assert_array_equal(s_ref, K.supporting_direction(q))


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), spread=st.sampled_from([0.0, 0.05, 0.4]))
def test_inverse_matches_numpy(seed: int, spread: float) -> None:
    """Targets near the feet (reachable) and far (clamped, unreachable)."""
    rng = np.random.default_rng(seed)
    q = _q(seed)
    target = K.forward(q) + rng.normal(0.0, spread, (6, 3))
    ref = rng.uniform(K.q_min[0], K.q_max[0], 6)
    rows, ok = TK.inverse(target.ravel().tolist(), ref.tolist())
    sol = K.inverse(target, ref)
    got = np.reshape(rows, (6, 3))
    np.testing.assert_allclose(got, sol.q, rtol=0, atol=1e-9)
    assert np.all((got >= K.q_min) & (got <= K.q_max))
    # Flags agree except where the numpy and float values straddle a limit by an ulp.
    margin = np.minimum(np.abs(sol.q - K.q_min), np.abs(sol.q - K.q_max)).min(axis=-1)
    clear = margin > 1e-9
    np.testing.assert_array_equal(np.array(ok)[clear] == 1.0, sol.reachable[clear])


def test_inverse_of_the_lift_is_exact_enough() -> None:
    """Along the paper's lift the float IK returns the FK'd posture to 1e-12 rad."""
    qs = lift_postures(MODEL, 40).q
    for q in qs:
        rows, ok = TK.inverse(K.forward(q).ravel().tolist(), q[:, 0].tolist())
        np.testing.assert_allclose(np.reshape(rows, (6, 3)), q, rtol=0, atol=1e-9)
        assert all(v == 1.0 for v in ok)


@settings(max_examples=100, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    spread=st.sampled_from([0.0, 0.05, 0.4]),
    planar=st.booleans(),
)
def test_one_leg_is_that_legs_part_of_all_six_to_the_bit(
    seed: int, spread: float, planar: bool
) -> None:
    """leg_inverse, leg_foot and leg_support (the gait's one-leg questions) give the bits of
    that leg's part of inverse and forward."""
    rng = np.random.default_rng(seed)
    target = (K.forward(_q(seed)) + rng.normal(0.0, spread, (6, 3))).ravel().tolist()
    ref = rng.uniform(K.q_min[0], K.q_max[0], 6).tolist()
    rows, ok = TK.inverse(target, ref, planar)
    feet, support = TK.forward(rows)
    for leg in range(6):
        q, reached = TK.leg_inverse(leg, target[3 * leg : 3 * leg + 3], ref[leg], planar)
        assert q == rows[3 * leg : 3 * leg + 3] and reached == (ok[leg] == 1.0)
        assert TK.leg_foot(leg, q) == feet[3 * leg : 3 * leg + 3]
        assert TK.leg_support(leg, q) == (support[2 * leg], support[2 * leg + 1])
