"""The body's yaw turned back by the holding legs (``pose_yaw``, docs/gait.md#holding): seen
only with loaded hooks on both sides, each foot moved against the yaw, across its U either way
and along it only towards the base."""

from __future__ import annotations

import math

import pytest

from asterisk_logs.analysis.lift import lift_postures
from asterisk_logs.controllers import make_controller
from asterisk_logs.errors import ParameterError
from asterisk_logs.gait.climb import ClimbGait, GaitParams
from asterisk_logs.gait.holding import HoldLaw
from asterisk_logs.gait.planning import Planner
from asterisk_logs.gait.pose import turn_foot, yaw_seen
from asterisk_logs.gait.swing import LadderEstimate
from asterisk_logs.geometry import RobotModel
from asterisk_logs.phases import GaitPhase, LegRole


def _feet(model: RobotModel) -> list[float]:
    g = ClimbGait(make_controller("proposed", model))
    return g._tk.feet(lift_postures(model, 2).q[1].ravel().tolist())


def test_the_yaw_is_seen_with_loaded_hooks_on_both_sides(model: RobotModel) -> None:
    feet = _feet(model)
    sides = {leg: feet[3 * leg + 1] for leg in range(6)}
    right = [leg for leg, y in sides.items() if y > 0.02]
    left = [leg for leg, y in sides.items() if y < -0.02]
    middle = [leg for leg, y in sides.items() if abs(y) <= 0.02]
    assert sorted(middle) == [0, 3] and len(right) == len(left) == 2

    def loaded(legs: list[int]) -> list[bool]:
        return [leg in legs for leg in range(6)]

    stance = [LegRole.STANCE] * 6
    assert yaw_seen(stance, feet, loaded([right[0], left[0]]))
    assert not yaw_seen(stance, feet, loaded([*right, *middle]))  # one side only
    assert not yaw_seen(stance, feet, loaded([]))  # nothing loaded
    moving = list(stance)
    moving[left[0]] = moving[left[1]] = LegRole.SWING
    assert not yaw_seen(moving, feet, loaded([right[0], *left]))


@pytest.mark.parametrize(
    ("s_d", "dx", "moved"),
    [
        ((1.0, 0.0), -0.001, (-0.001, 0.0)),  # along a horizontal U, towards its base: moves
        ((1.0, 0.0), 0.001, (0.0, 0.0)),  # away from the base: the hook would slide off
        ((0.0, 1.0), 0.001, (0.001, 0.0)),  # across a vertical U: either way
        ((0.0, -1.0), -0.001, (-0.001, 0.0)),
    ],
)
def test_a_foot_moves_across_its_u_either_way_and_along_it_only_to_its_base(
    s_d: tuple[float, float], dx: float, moved: tuple[float, float]
) -> None:
    p_d = [0.1, 0.05, 0.0] * 6
    turn_foot(p_d, 2, s_d, dx)
    assert p_d[6] - 0.1 == pytest.approx(moved[0], abs=1e-15)
    assert p_d[8] == pytest.approx(moved[1], abs=1e-15)
    assert p_d[:6] == [0.1, 0.05, 0.0] * 2 and p_d[9:] == [0.1, 0.05, 0.0] * 3


def test_a_slanted_u_moves_its_foot_by_the_parts_it_may(model: RobotModel) -> None:
    """A U at 30 deg: the across part of dx always, the along part only when it goes towards
    the base; never more than |dx|."""
    s = (math.cos(math.radians(30)), math.sin(math.radians(30)))
    for dx in (-0.002, 0.002):
        p_d = [0.0] * 18
        turn_foot(p_d, 0, s, dx)
        along = p_d[0] * s[0] + p_d[2] * s[1]
        across = -p_d[0] * s[1] + p_d[2] * s[0]
        assert across == pytest.approx(-dx * s[1], abs=1e-15)
        assert along == pytest.approx(min(dx * s[0], 0.0), abs=1e-15)
        assert math.hypot(p_d[0], p_d[2]) <= abs(dx) + 1e-15


@pytest.mark.parametrize("pose_yaw", [0.05, 0.0])
def test_the_hold_law_turns_the_feet_against_the_yaw(
    model: RobotModel, monkeypatch: pytest.MonkeyPatch, pose_yaw: float
) -> None:
    """Phase 1, every hook loaded, the ladder located 8 deg turned (x = x0 + x_y y): the
    right side's feet move towards -x and the left side's towards +x, by pose_yaw x_y y per
    sample where their U lets them; legs 0 and 3 (y = 0) hardly; 0 switches it off."""
    g = ClimbGait(
        make_controller("proposed", model),
        GaitParams().with_overrides(
            {
                "pose_yaw": pose_yaw,
                "seat_travel": 0.0,
                "squeeze_error": 0.0,
                "hold_ticks": 1e6,
                "hold_gain_x": 0.0,
            }
        ),
    )
    q = lift_postures(model, 2).q[1]
    g.reset(q)
    g.step(q)
    g.cycle.enter(GaitPhase.HOLD)
    feet, support = g._tk.forward(q.ravel().tolist())
    x_y = math.tan(math.radians(8.0))
    ladder = LadderEstimate(feet[0], x_y, 0.0, feet[2], 0.0, 1.0, 0.3)
    monkeypatch.setattr(Planner, "ladder", lambda *_: ladder)
    monkeypatch.setattr(HoldLaw, "hold_height", lambda _: ladder.at(0, 0.0)[1])  # no sag
    g.cycle.p_d = list(feet)
    for leg in range(6):  # every hook loaded, 3 mm towards its U's base
        g.cycle.p_d[3 * leg] -= 0.003 * support[2 * leg]
        g.cycle.p_d[3 * leg + 2] -= 0.003 * support[2 * leg + 1]
    before = list(g.cycle.p_d)
    g.step(q)
    for leg in range(6):
        i = 3 * leg
        dx = -pose_yaw * x_y * feet[i + 1]
        want = [before[i], before[i + 2]]
        if pose_yaw:
            p = [0.0] * 18
            turn_foot(p, 0, (support[2 * leg], support[2 * leg + 1]), dx)
            want = [want[0] + p[0], want[1] + p[2]]
        assert g.cycle.p_d[i] == pytest.approx(want[0], abs=1e-9), leg
        assert g.cycle.p_d[i + 2] == pytest.approx(want[1], abs=1e-9), leg
    if pose_yaw:
        right = [leg for leg in range(6) if feet[3 * leg + 1] > 0.02]
        assert any(g.cycle.p_d[3 * leg] < before[3 * leg] - 1e-5 for leg in right)


def test_pose_yaw_is_a_share_and_old_logs_ran_without_it() -> None:
    for bad in (-0.01, 2.0):
        with pytest.raises(ParameterError, match="pose_yaw"):
            GaitParams(pose_yaw=bad)
    assert GaitParams.legacy["pose_yaw"] == 0.0
