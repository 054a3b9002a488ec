"""One leg's move without physics: a caught hook backs in the way it came, and an approach at
the edge of the workspace goes on from nearer the rung (docs/gait.md, "Moving a leg")."""

from __future__ import annotations

import numpy as np
import pytest

from asterisk_logs.analysis.lift import lift_postures
from asterisk_logs.controllers import make_controller
from asterisk_logs.gait.climb import ClimbGait
from asterisk_logs.gait.params import PAIRS, SETTLE_TICKS
from asterisk_logs.geometry import RobotModel
from asterisk_logs.phases import GaitPhase, LegRole


def _gait(model: RobotModel, leg: int, role: LegRole, phase: GaitPhase) -> ClimbGait:
    gait = ClimbGait(make_controller("proposed", model))
    q0 = lift_postures(model, 2).q[0]
    gait.reset(q0)
    gait.step(q0)  # the first record
    gait.cycle.phase = phase
    gait.cycle.role[leg] = role
    gait.cycle.pair_at = PAIRS[phase - 1].index(leg)
    gait.move.sub_tick = 0
    return gait


def test_a_caught_hook_backs_in_the_way_its_exit_came(model: RobotModel) -> None:
    """The foot stays where it is (held by its rung), so the exit's error grows until the hook
    is caught; backing in then retraces the exit's commands, last first, to where it began.
    The foot sags 3 mm across the U, so the trim bends the exit off the U's axis (as an exit
    turned at the workspace's edge leaves it): a way back along the axis would not retrace it."""
    leg = 1
    gait = _gait(model, leg, LegRole.UNHOOK, GaitPhase.LEFT)
    q0 = lift_postures(model, 2).q[0].copy()
    q0[leg, 1] += 0.015  # J2 off its command: the measured foot lies ~3 mm off
    out: list[tuple[float, float]] = []
    for _ in range(200):
        gait.step(q0)
        out.append((gait.cycle.p_d[3 * leg], gait.cycle.p_d[3 * leg + 2]))
        if gait.move.backing:
            break
    assert gait.move.backing and gait.stop_reason is None
    exit_path = _distinct(out[SETTLE_TICKS - 1 :])  # from where the hook rested, out
    assert len(exit_path) > 5
    back: list[tuple[float, float]] = []
    while gait.move.backing:
        gait.step(q0)
        back.append((gait.cycle.p_d[3 * leg], gait.cycle.p_d[3 * leg + 2]))
    assert _distinct(back) == exit_path[-2::-1]  # every command of the exit, in reverse
    _, support = gait._tk.forward(q0.ravel().tolist())
    sx, sz = support[2 * leg], support[2 * leg + 1]
    x0, z0 = exit_path[0]
    off_axis = max(abs((x - x0) * -sz + (z - z0) * sx) for x, z in exit_path)
    assert off_axis > 0.001
    assert gait.move.unhook_try == 1 and gait.move.trail == []


def _distinct(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """``points`` without repeats of the one before."""
    return [p for k, p in enumerate(points) if k == 0 or p != points[k - 1]]


def _edge_rung(gait: ClimbGait, leg: int) -> tuple[float, float]:
    """A rung whose hook point is out of reach 30 mm out along the U and in reach nearer (a
    leg near its J1 cannot fold): found along a line of points below the leg's foot."""
    plan = gait.mover.plan
    x, z = gait.cycle.p_d[3 * leg], gait.cycle.p_d[3 * leg + 2]
    for dz in np.arange(0.0, 0.2, 0.001):
        for dx in np.arange(-0.06, 0.06, 0.001):
            rung = (float(x + dx), float(z - dz))
            far = plan.hook_point(leg, rung, gait.gait.clearance)
            near = plan.hook_point(leg, rung, gait.gait.min_clearance)
            if far is None and near is not None and plan.hook_point(leg, rung, 0.0) is not None:
                return rung
    raise AssertionError("no rung at the workspace's edge found")


def test_an_approach_at_the_workspace_edge_goes_on_from_nearer_the_rung(
    model: RobotModel,
) -> None:
    leg = 3
    gait = _gait(model, leg, LegRole.APPROACH, GaitPhase.MID)
    g = gait.gait
    rung = _edge_rung(gait, leg)
    mv = gait.move
    mv.rung_point = mv.aim = rung
    mv.approach_dir = gait.mover.plan.posture_support(leg, rung)
    mv.s = g.clearance + gait.mover.approach_step
    mv.sub_tick = SETTLE_TICKS + 1  # past the settling samples
    q0 = lift_postures(model, 2).q[0]
    gait.step(q0)
    assert not any("found no rung" in e for e in gait.events)
    assert mv.tries == 0 and mv.path  # on to the nearest start it reaches, sample by sample
    assert g.min_clearance - 1e-9 <= mv.s < g.clearance
    end = gait.mover.plan.hook_point(leg, rung, mv.s)
    assert end is not None and mv.path[-1] == pytest.approx(end, abs=1e-12)
