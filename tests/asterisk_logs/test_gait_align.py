"""A moving leg's J1 turned to its rung's roll (``align_roll``, docs/gait.md#moving-a-leg):
the U runs along the rung as the other hooks locate it, the command stays in the turned leg
plane, and the leg turns back into its plane of before once it is seated."""

from __future__ import annotations

import math

import numpy as np
import pytest

from asterisk_logs.analysis.lift import lift_postures
from asterisk_logs.controllers import make_controller
from asterisk_logs.gait.climb import ClimbGait, GaitParams
from asterisk_logs.gait.params import ALIGN_MAX_RAD, ALIGN_STEP_RAD
from asterisk_logs.gait.planning import Planner
from asterisk_logs.gait.swing import LadderEstimate
from asterisk_logs.geometry import RobotModel
from asterisk_logs.kinematics import kinematics
from asterisk_logs.phases import GaitPhase, LegRole

ROLL = math.radians(5.0)


@pytest.mark.parametrize("leg", range(6))
@pytest.mark.parametrize("slope", [0.0, math.tan(math.radians(10.0)), -0.3])
def test_j1_along_turns_the_joint_axes_along_the_line(
    model: RobotModel, leg: int, slope: float
) -> None:
    """The J2/J3 axis, perpendicular to the leg's radial direction in the body plane, runs
    along (y, z) = (1, slope): a stretched leg points from J1 across that line. The angle is
    the one nearest the reference (the leg is not folded over)."""
    tk = kinematics(model).tick
    ref = model.ladder_q1_rad[leg]
    q1 = tk.j1_along(leg, slope, ref)
    q = [0.0] * 18
    q[3 * leg] = q1
    p = tk.foot(leg, q)
    _, j1_y, j1_z, _ = tk._legs[leg]
    uy, uz = p[1] - j1_y, p[2] - j1_z
    assert abs(uy + uz * slope) < 1e-9 * math.hypot(uy, uz)
    assert abs(q1 - ref) < math.pi / 2


def test_a_target_in_the_turned_plane_keeps_its_height(model: RobotModel) -> None:
    """plane_y puts a target at height z into the plane of J1 = q1: the planar inverse then
    reaches that very height; a target left at the untilted y lands lower."""
    tk = kinematics(model).tick
    leg = 5
    q = list(lift_postures(model, 2).q[1].ravel())
    q1 = model.ladder_q1_rad[leg] + math.radians(10.0)
    feet = tk.feet(q)
    z = feet[3 * leg + 2] + 0.05
    on = list(feet)
    on[3 * leg + 1], on[3 * leg + 2] = tk.plane_y(leg, q1, z), z
    ref = [q[3 * k] for k in range(6)]
    ref[leg] = q1
    qs, ok = tk.inverse(on, ref, True)
    assert ok[leg] == 1.0 and abs(tk.foot(leg, qs)[2] - z) < 1e-9
    off = list(on)
    off[3 * leg + 1] = feet[3 * leg + 1]
    qs, _ = tk.inverse(off, ref, True)
    assert abs(tk.foot(leg, qs)[2] - z) > 1e-4


def _leaving(model: RobotModel, monkeypatch: pytest.MonkeyPatch, **gait: float) -> ClimbGait:
    """The first sample of phase 2 (leg 1 moves first) with the rungs rolled ROLL in the body
    frame as the hooks locate them."""
    rolled = LadderEstimate(0.1, 0.0, 0.0, 0.0, math.tan(ROLL), 1.0, 0.3)
    monkeypatch.setattr(Planner, "ladder", lambda *_: rolled)
    g = ClimbGait(make_controller("proposed", model), GaitParams().with_overrides(gait))
    q1 = lift_postures(model, 2).q[1]
    g.reset(q1)
    g.step(q1)
    g.cycle.enter(GaitPhase.LEFT)
    return g


def test_a_moving_leg_turns_j1_to_its_rungs_roll_in_steps(
    model: RobotModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    g = _leaving(model, monkeypatch)
    q = lift_postures(model, 2).q[1]
    home = g.cycle.q_cmd[3]
    goal = g._tk.j1_along(1, math.tan(ROLL), home)
    assert abs(goal - home) == pytest.approx(ROLL, abs=1e-3)
    turns = []
    for _ in range(15):
        g.step(q)
        turns.append(g.cycle.q_cmd[3])
    assert g.cycle.role[1] == LegRole.UNLOAD and g.cycle.j1_goal[1] == pytest.approx(goal)
    steps = np.abs(np.diff([home, *turns]))
    assert steps.max() <= ALIGN_STEP_RAD + 1e-12 and turns[-1] == pytest.approx(goal)
    # The command stays in the turned plane: its foot is where the gait commands it.
    foot = g._tk.foot(1, g.cycle.q_cmd)
    assert np.allclose(foot, g.cycle.p_d[3:6], atol=1e-9)


def test_the_turn_is_limited_and_off_without_align_roll(
    model: RobotModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    q = lift_postures(model, 2).q[1]
    off = _leaving(model, monkeypatch, align_roll=0.0)
    home = off.cycle.q_cmd[3]
    off.step(q)
    assert off.cycle.role[1] == LegRole.UNLOAD and not off.cycle.j1_goal
    assert off.cycle.q_cmd[3] == home
    steep = LadderEstimate(0.1, 0.0, 0.0, 0.0, math.tan(0.5), 1.0, 0.3)
    monkeypatch.setattr(Planner, "ladder", lambda *_: steep)
    g = ClimbGait(make_controller("proposed", model))
    g.reset(q)
    g.step(q)
    g.cycle.enter(GaitPhase.LEFT)
    g.step(q)
    assert abs(g.cycle.j1_goal[1] - home) == pytest.approx(ALIGN_MAX_RAD)


def test_a_seated_leg_turns_back_and_the_pair_waits_for_it(
    model: RobotModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Seated, the leg turns back into its plane of before (holding its rung), and the next
    phase starts only when it is there."""
    g = _leaving(model, monkeypatch)
    q = lift_postures(model, 2).q[1]
    home = g.cycle.q_cmd[3]
    for _ in range(15):
        g.step(q)
    foot = (g.cycle.p_d[3], g.cycle.p_d[5])
    g.mover.approach._seated(1, 0.0, foot)
    g.cycle.pair_at = 2  # the pair is done but for the turn back
    assert g.cycle.j1_goal == {1: home}
    for _ in range(5):
        g.step(q)
    assert g.cycle.phase == GaitPhase.LEFT and 1 in g.cycle.j1_goal
    for _ in range(15):
        g.step(q)
    assert g.cycle.q_cmd[3] == home and 1 not in g.cycle.j1_goal
    assert g.cycle.phase == GaitPhase.MID
