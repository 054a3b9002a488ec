"""Holding servos kept short of their stall (``servo_spare``, docs/gait.md#holding): a holding
leg whose J2 or J3 error passes its share of the stall error gives way until it is back
there, and no further; moving legs and legs under the limit keep their commands."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from asterisk_logs.analysis.lift import lift_postures
from asterisk_logs.controllers import make_controller
from asterisk_logs.dynamixel.table import RAD_PER_COUNT
from asterisk_logs.errors import ParameterError
from asterisk_logs.gait.climb import ClimbGait, GaitParams
from asterisk_logs.gait.margin import SPARE_GAIN, STALL_ERROR_RAD, spare_servos
from asterisk_logs.geometry import RobotModel
from asterisk_logs.phases import GaitPhase

SPARE = 0.85
LIMIT = SPARE * STALL_ERROR_RAD


def test_the_stall_error_is_the_dx117_compliance_slope() -> None:
    """32 counts of 300/1023 deg: 9.38 deg, where the factory slope reaches the stall torque."""
    assert pytest.approx(32 * RAD_PER_COUNT, rel=1e-12) == STALL_ERROR_RAD
    assert math.degrees(STALL_ERROR_RAD) == pytest.approx(9.384, abs=1e-3)


def _loaded(model: RobotModel, leg: int, press_m: float) -> tuple[list[float], list[float]]:
    """The lift's end posture as measured, and feet commanded ``press_m`` below it for
    ``leg`` (its servos loaded as a stalled leg's are), the others where they are."""
    q = lift_postures(model, 2).q[1].ravel().tolist()
    g = ClimbGait(make_controller("proposed", model))
    feet = g._tk.feet(q)
    p_d = list(feet)
    p_d[3 * leg + 2] -= press_m
    return q, p_d


def _joint_error(g: ClimbGait, p_d: list[float], q: list[float], leg: int) -> float:
    q_cmd, _ = g._tk.inverse(p_d, q[0::3], True)
    return max(abs(q_cmd[3 * leg + j] - q[3 * leg + j]) for j in (1, 2))


def test_a_holding_leg_past_the_limit_gives_way_to_it_and_no_further(
    model: RobotModel,
) -> None:
    """A stalled leg 3 (its foot held 25 mm from its command: J2 or J3 past the stall error)
    gives way sample by sample, through the real inverse kinematics, until its joint error is
    back at the limit; never past it. Leg 1, 1 mm off, is not touched."""
    g = ClimbGait(make_controller("proposed", model))
    q, p_d = _loaded(model, 3, 0.025)
    p_d[3 * 1 + 2] -= 0.001
    feet = g._tk.feet(q)
    start = _joint_error(g, p_d, q, 3)
    assert start > STALL_ERROR_RAD
    leg1 = p_d[3:6]
    errors = []
    for _ in range(60):
        q_cmd, _ = g._tk.inverse(p_d, q[0::3], True)
        moved = spare_servos(p_d, feet, q, q_cmd, [True] * 6, spare=SPARE)
        errors.append(_joint_error(g, p_d, q, 3))
        if not moved:
            break
    assert p_d[3:6] == leg1
    assert all(b < a for a, b in itertools.pairwise(errors))  # gives way steadily
    assert LIMIT * 0.99 < errors[-1] < LIMIT * 1.01  # back at the limit, not below it
    assert min(errors) > LIMIT  # and never below it


def test_one_sample_takes_its_share_of_the_excess_off_the_foot_error(model: RobotModel) -> None:
    """The foot error shrinks by 1 - SPARE_GAIN (1 - limit / error); the y command and the
    other legs stay; a moving leg (not holding) and ``spare`` 0 are left alone."""
    g = ClimbGait(make_controller("proposed", model))
    q, p_d = _loaded(model, 3, 0.025)
    feet = g._tk.feet(q)
    q_cmd, _ = g._tk.inverse(p_d, q[0::3], True)
    err = max(abs(q_cmd[9 + j] - q[9 + j]) for j in (1, 2))
    k = 1.0 - SPARE_GAIN * (1.0 - LIMIT / err)
    for holding, spare in (([True] * 3 + [False] + [True] * 2, SPARE), ([True] * 6, 0.0)):
        before = list(p_d)
        assert spare_servos(before, feet, q, q_cmd, holding, spare=spare) == []
        assert before == p_d
    out = list(p_d)
    assert spare_servos(out, feet, q, q_cmd, [True] * 6, spare=SPARE) == [3]
    assert out[10] == p_d[10] and out[:9] == p_d[:9] and out[12:] == p_d[12:]
    assert out[11] - feet[11] == pytest.approx(k * (p_d[11] - feet[11]), rel=1e-12)
    assert out[9] - feet[9] == pytest.approx(k * (p_d[9] - feet[9]), abs=1e-15)


@pytest.mark.parametrize("spare", [SPARE, 0.0])
def test_the_gait_gives_way_for_a_stalled_holding_servo(model: RobotModel, spare: float) -> None:
    """In phase 1, leg 3 stalled (its measured posture stays while its command asks 25 mm
    more): the gait's command gives way to the limit and says so once; with ``servo_spare``
    0 the command stays past the stall."""
    g = ClimbGait(
        make_controller("proposed", model),
        GaitParams().with_overrides({"servo_spare": spare, "seat_travel": 0.0, "hold_ticks": 1e6}),
    )
    q_arr = lift_postures(model, 2).q[1]
    q = q_arr.ravel().tolist()
    g.reset(q_arr)
    g.step(q_arr)
    g.cycle.enter(GaitPhase.HOLD)
    _, p_d = _loaded(model, 3, 0.025)
    g.cycle.p_d = p_d
    g.cycle.q_cmd, _ = g._tk.inverse(p_d, q[0::3], True)
    for _ in range(80):
        g.step(q_arr)
    err = max(abs(g.cycle.q_cmd[9 + j] - q[9 + j]) for j in (1, 2))
    events = [e for e in g.drain_events() if "near stall" in e]
    if spare:
        assert LIMIT * 0.95 < err < STALL_ERROR_RAD
        assert events == ["gait: leg 3 holds a servo near stall: its command gives way"]
    else:
        assert err > STALL_ERROR_RAD and not events


def test_servo_spare_is_a_share_and_old_logs_ran_without_it() -> None:
    for bad in (-0.1, 1.5):
        with pytest.raises(ParameterError, match="servo_spare"):
            GaitParams(servo_spare=bad)
    assert GaitParams.legacy["servo_spare"] == 0.0
    assert np.isclose(GaitParams().servo_spare, SPARE)
