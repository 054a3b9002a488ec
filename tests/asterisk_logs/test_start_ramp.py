"""start_ramp: the corrections of the first samples after a reset ramp in; 0 is the step."""

from __future__ import annotations

import numpy as np
import pytest

from asterisk_logs.controllers import make_controller
from asterisk_logs.errors import ParameterError
from tests.asterisk_logs.controller_cases import MODEL, NAMES, Q0


def _run(name: str, overrides: dict[str, str], qs: np.ndarray) -> list:
    ctl = make_controller(name, MODEL, overrides)
    ctl.reset(qs[0])
    out = []
    for q in qs:
        ctl.step(q, 0.0)
        out.append(ctl.state)
    return out


@pytest.mark.parametrize("name", NAMES)
def test_start_ramp_scales_the_first_corrections_and_forced_replay_agrees(name: str) -> None:
    rng = np.random.default_rng(5)
    qs = Q0 + rng.normal(0.0, 0.002, (30, 6, 3))
    step = _run(name, {"start_ramp": "0"}, qs)
    ramp = _run(name, {"start_ramp": "10"}, qs)
    default = _run(name, {}, qs)  # the calibrated 50 samples: still ramping at tick 29
    assert default[-1].p_d.tolist() == _run(name, {"start_ramp": "50"}, qs)[-1].p_d.tolist()
    assert not np.allclose(default[-1].p_d, step[-1].p_d)
    # Tick 0: p_d (the measured feet) plus a tenth of the step's correction, in x and z.
    before = np.array(step[0].p)  # reset: p_d := these feet
    for axis in (0, 2):
        want = before[:, axis] + (np.array(step[0].p_d)[:, axis] - before[:, axis]) * 0.1
        np.testing.assert_allclose(np.array(ramp[0].p_d)[:, axis], want, atol=1e-12)
    assert not np.allclose(ramp[5].p_d, step[5].p_d)
    # Forced replay of the ramped run answers each tick as the steps did.
    ctl = make_controller(name, MODEL, {"start_ramp": "10"})
    ctl.reset(qs[0])
    ctl.step(qs[0], 0.0)
    p_d = np.array([s.p_d for s in ramp])
    z_ref = np.array([s.z_ref for s in ramp])
    out = ctl.forced(qs[1:], p_d[:-1], z_ref[:-1], np.zeros(29), since_reset=np.arange(1.0, 30.0))
    np.testing.assert_allclose(out[:, 18:36].reshape(-1, 6, 3), p_d[1:], rtol=0, atol=1e-12)


def test_start_ramp_is_refused_outside_its_range() -> None:
    with pytest.raises(ParameterError, match="start_ramp"):
        make_controller("proposed", MODEL, {"start_ramp": "-1"})


@pytest.mark.parametrize("name", NAMES)
def test_a_reset_onto_held_goals_does_not_ramp(name: str) -> None:
    """A gait switching the controller on mid-run (reset with the goals the servos hold)
    has no step in the goals to soften: the corrections come at full gain at once."""
    rng = np.random.default_rng(7)
    qs = Q0 + rng.normal(0.0, 0.002, (5, 6, 3))
    held = qs[0] + 0.001

    def first(ramp: str, goals: np.ndarray | None) -> np.ndarray:
        ctl = make_controller(name, MODEL, {"start_ramp": ramp})
        ctl.reset(qs[0], goals)
        ctl.step(qs[1], 0.0)
        return np.array(ctl.state.p_d)

    np.testing.assert_array_equal(first("50", held), first("0", held))
    # From the measured posture the goals step, and the corrections ramp in.
    assert not np.allclose(first("50", None), first("0", None))
