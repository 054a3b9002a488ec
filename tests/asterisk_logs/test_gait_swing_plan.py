"""How a swing is planned and kept on its rung (docs/gait.md#moving-a-leg): the corner paths
clear of every rung, a searched path where none is, and a swing planned again when its rung
moves (``swing_track``) while the body turns under the other legs."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from asterisk_logs.analysis.lift import lift_postures
from asterisk_logs.controllers import make_controller
from asterisk_logs.gait.climb import ClimbGait, GaitParams
from asterisk_logs.gait.params import TRACK_TICKS
from asterisk_logs.gait.planning import Planner
from asterisk_logs.gait.swing import PASS_OVER_M, LadderEstimate, sample_path
from asterisk_logs.geometry import RobotModel
from asterisk_logs.phases import GaitPhase, LegRole

LEG = 1


def _swinging(
    model: RobotModel, monkeypatch: pytest.MonkeyPatch, **gait: float
) -> tuple[ClimbGait, LadderEstimate, np.ndarray]:
    """Leg 1 planned to swing in phase 2 from 30 mm out of its rung, the ladder where the
    feet of the lift's end posture put it (then fixed: the test moves it)."""
    g = ClimbGait(make_controller("proposed", model), GaitParams().with_overrides(gait))
    q = lift_postures(model, 2).q[1]
    g.reset(q)
    g.step(q)
    t = g._tk
    feet = t.feet(q.ravel().tolist())
    e = [0.0] * 18
    _, support = t.forward(q.ravel().tolist())
    ladder = g.plan.ladder(feet, e, support, LEG)
    monkeypatch.setattr(Planner, "ladder", lambda *_: ladder)
    g.cycle.phase = GaitPhase.LEFT
    i = 3 * LEG
    rung = ladder.at(g.cycle.rung[LEG], feet[i + 1])
    g.move.rung_point = rung
    sx, sz = support[2 * LEG], support[2 * LEG + 1]
    g.cycle.set_foot(LEG, (rung[0] + 0.03 * sx, rung[1] + 0.03 * sz))
    g.plan.plan_swing(LEG, feet, e, support)
    assert g.cycle.role[LEG] == LegRole.SWING and g.move.path
    return g, ladder, q


def _follow(g: ClimbGait, ticks: int) -> None:
    """Samples in which every foot is where it is commanded (no load, no strike)."""
    for _ in range(ticks):
        q, _ = g._tk.inverse(g.cycle.p_d, g.cycle.q_cmd[0::3], True)
        g.step(np.array(q).reshape(6, 3))


@pytest.mark.parametrize("moved_mm", [15.0, 40.0])
def test_a_swing_is_planned_again_when_its_rung_moves(
    model: RobotModel, monkeypatch: pytest.MonkeyPatch, moved_mm: float
) -> None:
    g, ladder, _ = _swinging(model, monkeypatch)
    before = g.move.swing_target
    shifted = dataclasses.replace(ladder, x0=ladder.x0 - moved_mm * 1e-3)
    monkeypatch.setattr(Planner, "ladder", lambda *_: shifted)
    _follow(g, TRACK_TICKS + 1)
    events = g.drain_events()
    assert any(
        f"leg 1's rung moved {moved_mm:.0f} mm while it swung: plans again" in x for x in events
    )
    assert g.move.swing_target[0] == pytest.approx(before[0] - moved_mm * 1e-3, abs=1e-9)
    # The new path ends at the hook point of the moved rung, passing every rung clear.
    end = g.plan.hook_point(LEG, g.move.swing_target, g.move.s)
    assert end is not None and g.move.path[-1] == pytest.approx(end, abs=1e-9)
    rung = g.move.swing_target
    far = [p for p in g.move.path if math.dist(p, end) > PASS_OVER_M]
    assert min(math.dist(p, rung) for p in far) >= PASS_OVER_M - 1e-4


def test_a_rung_that_moves_less_keeps_the_path(
    model: RobotModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Less than swing_track (9 mm): the path goes on as planned."""
    g, ladder, _ = _swinging(model, monkeypatch)
    plan = list(g.move.path)
    shifted = dataclasses.replace(ladder, x0=ladder.x0 - 0.006)
    monkeypatch.setattr(Planner, "ladder", lambda *_: shifted)
    _follow(g, 2 * TRACK_TICKS)
    assert g.move.path == plan[2 * TRACK_TICKS :]
    assert not any("plans again" in x for x in g.drain_events())


def test_without_swing_track_the_path_is_kept(
    model: RobotModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    g, ladder, _ = _swinging(model, monkeypatch, swing_track=0.0)
    plan = list(g.move.path)
    shifted = dataclasses.replace(ladder, x0=ladder.x0 - 0.040)
    monkeypatch.setattr(Planner, "ladder", lambda *_: shifted)
    _follow(g, 2 * TRACK_TICKS)
    assert g.move.path == plan[2 * TRACK_TICKS :]


def test_a_replan_beside_the_next_rung_goes_around_it(
    model: RobotModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    """After a strike the foot may stop under its next rung (leg 1 at 345 mm: 17 mm below
    it, 13 mm behind). A corner path would cross under the rung at that height; the plan
    keeps every point clear of it (or no nearer than the foot already is)."""
    g, _, _ = _swinging(model, monkeypatch)
    target = g.move.swing_target
    here = (target[0] + 0.013, target[1] - 0.017)
    g.cycle.set_foot(LEG, here)
    q = np.array(g.cycle.q_cmd)
    t = g._tk
    feet = t.feet(q.tolist())
    _, support = t.forward(q.tolist())
    g.plan.plan_swing(LEG, feet, [0.0] * 18, support)
    assert g.stop_reason is None and g.move.path
    start = math.dist(here, target)
    end = g.plan.hook_point(LEG, target, g.move.s)
    assert end is not None
    for p in sample_path([here, *g.move.path], 0.001):
        d = math.dist(p, target)
        assert d >= PASS_OVER_M - 1e-4 or d >= start - 1e-4 or math.dist(p, end) <= PASS_OVER_M
