"""The controllers' float step path against their numpy step methods, and the checks of what
goes in and comes out of a step."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from asterisk_logs.controllers import (
    ControllerState,
    ForceDistributionController,
    Measurement,
    make_controller,
)
from asterisk_logs.errors import MeasurementError
from tests.asterisk_logs.controller_cases import MODEL, NAMES, Q0, K


# ------------------------------------------------------- float path vs numpy methods
def _run_pair(seed: int, steps: int, d_move: float, spread: float) -> None:
    rng = np.random.default_rng(seed)
    fused = ForceDistributionController(MODEL)
    ref = ForceDistributionController(MODEL)
    ref.fused = False
    q0 = Q0 + rng.normal(0.0, spread, Q0.shape)
    fused.reset(q0)
    ref.reset(q0)
    q = q0
    for _ in range(steps):
        q = np.clip(q + rng.normal(0.0, spread, Q0.shape), K.q_min, K.q_max)
        a = fused.step(q, d_move)
        b = ref.step(q, d_move)
        # Equal values (numpy's SIMD max may pick the other zero of ±0, nothing else).
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(fused.state.values, ref.state.values)
        assert fused.state.e_zsum == ref.state.e_zsum
        assert fused.state.z_ref == ref.state.z_ref


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    d_move=st.sampled_from([0.0, -0.001, 0.002]),
    spread=st.sampled_from([0.0, 0.002, 0.05, 0.5]),
)
def test_float_path_equals_the_numpy_step_methods(seed: int, d_move: float, spread: float) -> None:
    """The proposed controller's fused float update is its numpy methods, value for value."""
    _run_pair(seed, 8, d_move, spread)


def test_float_path_equals_numpy_over_a_long_lift() -> None:
    _run_pair(7, 400, -0.001, 0.003)


def test_overriding_a_step_method_uses_the_numpy_path() -> None:
    class Doubled(ForceDistributionController):
        def force_margin(self, s_z: np.ndarray, e_x: np.ndarray) -> np.ndarray:
            return 2.0 * super().force_margin(s_z, e_x)

    plain = ForceDistributionController(MODEL)
    doubled = Doubled(MODEL)
    for ctl in (plain, doubled):
        ctl.reset(Q0)
        ctl.step(Q0 + 0.003, -0.001)
    assert doubled.fused_update([], [], [], [], 0.0) is None
    np.testing.assert_allclose(doubled.state.f_m, 2.0 * plain.state.f_m, rtol=1e-15, atol=0)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_measurements_are_refused(name: str, bad: float) -> None:
    ctl = make_controller(name, MODEL)
    ctl.reset(Q0)
    ctl.step(Q0, 0.0)
    before = ctl.state
    q = Q0.copy()
    q[2, 1] = bad
    with pytest.raises(MeasurementError, match=r"leg 2 \[1\]"):
        ctl.step(q, 0.0)
    with pytest.raises(MeasurementError, match="d_move"):
        ctl.step(Q0, bad)
    assert ctl.state is before  # nothing half-done
    ctl.step(Q0, 0.0)
    assert ctl.state.tick == before.tick + 1


def test_a_controller_computing_nan_is_named() -> None:
    class Broken(ForceDistributionController):
        def x_command(self, m: Measurement, s_x: np.ndarray, p_ave_x: np.ndarray) -> np.ndarray:
            return m.p_dx / 0.0 * 0.0  # NaN

    ctl = Broken(MODEL)
    ctl.reset(Q0)
    with np.errstate(all="ignore"), pytest.raises(MeasurementError, match="non-finite foot"):
        ctl.step(Q0, 0.0)


@pytest.mark.parametrize("name", NAMES)
def test_state_is_read_only_and_round_trips(name: str) -> None:
    ctl = make_controller(name, MODEL)
    ctl.reset(Q0)
    ctl.step(Q0 + 0.002, -0.001)
    s = ctl.state
    with pytest.raises(ValueError, match="read-only"):
        s.p_d[0, 0] = 1.0
    fields = {n: getattr(s, n) for n in (*s.ARRAY_FIELDS, *s.SCALAR_FIELDS)}
    again = ControllerState.from_arrays(**fields)
    assert again.identical(s)
    with pytest.raises(ValueError, match="missing state fields: z_ref"):
        ControllerState.from_arrays(**{k: v for k, v in fields.items() if k != "z_ref"})
