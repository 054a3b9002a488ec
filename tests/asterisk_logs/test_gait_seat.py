"""The approach's proof of a seat across the U (``seat_wiggle``, docs/gait.md#moving-a-leg):
a rung in the U's channel holds the press on both sides, a rung beside a prong lets it go on
one side, and such a seat is refused (the approach pushes on). On by default; 0: off."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from asterisk_logs.analysis.lift import lift_postures
from asterisk_logs.controllers import make_controller
from asterisk_logs.gait.climb import ROLES, ClimbGait, GaitParams
from asterisk_logs.gait.params import PRESS_TICKS
from asterisk_logs.geometry import RobotModel
from asterisk_logs.phases import GaitPhase, LegRole

LEG = 2
#: The proof's travel each way across the U [m]: the play (2.5 mm) and 3 mm more.
WIGGLE = 0.0055


def _pressed(
    model: RobotModel, depth: float = 0.005, **gait: float
) -> tuple[ClimbGait, np.ndarray]:
    """Phase 1, leg 2 put back on its rung: its approach pressed ``depth`` onto the U's base,
    the press proof about to pass. Returns the gait and the measured posture (the servos
    hold)."""
    gait = {"seat_travel": 0.0, "seat_wiggle": WIGGLE} | gait  # no phase-1 presses first
    g = ClimbGait(make_controller("proposed", model), GaitParams().with_overrides(gait))
    q1 = lift_postures(model, 2).q[1]
    g.reset(q1)
    g.step(q1)
    g.cycle.enter(GaitPhase.HOLD)
    g.step(q1)
    feet, support = g._tk.forward(q1.ravel().tolist())
    i = 3 * LEG
    sx, sz = support[2 * LEG], support[2 * LEG + 1]
    g.cycle.reseat = [LEG]
    g.cycle.role[LEG] = LegRole.APPROACH
    g.move.approach_dir = (sx, sz)
    g.move.aim = g.move.rung_point = (feet[i], feet[i + 2])
    g.move.sub_tick, g.move.s, g.move.baseline, g.move.press = 100, 0.0, 0.0, PRESS_TICKS
    g.cycle.p_d[i] = feet[i] - depth * sx
    g.cycle.p_d[i + 2] = feet[i + 2] - depth * sz
    g.move.press_across = 0.0
    e = [a - b for a, b in zip(g.cycle.p_d, feet, strict=True)]
    g.move.press_holders = g.cycle.holders_foot(e, LEG)
    g.cycle.q_cmd, _ = g._tk.inverse(list(g.cycle.p_d), g.cycle.q_cmd[0::3])
    return g, q1


def _run(
    g: ClimbGait, measured: Callable[[ClimbGait], np.ndarray], ticks: int
) -> tuple[list[str], list[float]]:
    """Steps with the posture ``measured`` gives; the events and the command's offsets
    across the approach (in the leg plane) from where the press left it."""
    i = 3 * LEG
    ax, az = g.move.approach_dir
    x0, z0 = g.cycle.p_d[i], g.cycle.p_d[i + 2]
    events: list[str] = []
    offsets: list[float] = []
    for _ in range(ticks):
        g.step(measured(g))
        events += g.drain_events()
        offsets.append((g.cycle.p_d[i] - x0) * -az + (g.cycle.p_d[i + 2] - z0) * ax)
        if g.cycle.role[LEG] != LegRole.APPROACH:
            break
    return events, offsets


def test_a_rung_in_the_u_holds_the_press_on_both_sides(model: RobotModel) -> None:
    """The rung holds the hook wherever its command goes (the measured posture stays): the
    command goes seat_wiggle across each way, and the leg is seated, resting where it is."""
    g, q1 = _pressed(model)
    feet, _ = g._tk.forward(q1.ravel().tolist())
    events, offsets = _run(g, lambda _: q1, 80)
    w = g.gait.seat_wiggle
    assert any(f"leg {LEG} seated on rung -1" in e and "held 5.0/5.0 mm" in e for e in events)
    assert g.cycle.role[LEG] == ROLES.index("stance") and g.cycle.reseat == []
    assert abs(max(offsets) - w) < 1e-6 and abs(min(offsets) + w) < 1e-6
    i = 3 * LEG
    assert math.hypot(g.cycle.p_d[i] - feet[i], g.cycle.p_d[i + 2] - feet[i + 2]) < 0.001


def test_a_rung_beside_a_prong_loses_the_press_on_one_side(model: RobotModel) -> None:
    """Moving away from a rung that rests on a prong's outside, the hook follows its command
    (the measured posture is the last command): the seat is refused and the approach pushes
    on past the contact instead."""
    g, q1 = _pressed(model)
    s0 = g.move.s

    def measured(gait: ClimbGait) -> np.ndarray:
        free = gait.move.wiggle >= 3  # the far side: nothing holds the hook
        return np.array(gait.cycle.q_cmd).reshape(q1.shape) if free else q1

    events, _ = _run(g, measured, 40)
    assert any(f"leg {LEG} lost its press across the U" in e for e in events)
    assert not any("seated" in e for e in events)
    assert g.cycle.role[LEG] == ROLES.index("approach") and g.move.s < s0


@pytest.mark.parametrize(("press_s", "verdict"), [(0.004, "stands a prong"), (-0.003, "seated")])
def test_a_hard_press_is_a_prong_tip_only_where_a_tip_can_meet_the_rung(
    model: RobotModel, press_s: float, verdict: str
) -> None:
    """A press above caught_error that holds on both sides: a prong's tip standing on the rung
    if the contact began short of the rung estimate (the tip meets the rung 15 mm before the
    base would), the U's base pressed on if it began past it."""
    g, q1 = _pressed(model, depth=0.009)
    g.move.press_s = press_s
    events, _ = _run(g, lambda _: q1, 80)
    assert any(f"leg {LEG} {verdict}" in e for e in events)
    seated = g.cycle.role[LEG] == ROLES.index("stance")
    assert seated == (verdict == "seated")


def test_without_the_proof_the_press_alone_seats(model: RobotModel) -> None:
    """seat_wiggle = 0 (off; logs from before the proof): seated on the first sample after the
    press."""
    g, q1 = _pressed(model, seat_wiggle=0.0)
    events, offsets = _run(g, lambda _: q1, 1)
    assert any(f"leg {LEG} seated on rung -1" in e and "held" not in e for e in events)
    assert offsets == [offsets[0]] and g.cycle.role[LEG] == ROLES.index("stance")


def _body_pushed_off(model: RobotModel, q1: np.ndarray, along: float) -> np.ndarray:
    """The posture measured when the body moved ``along`` [m] along leg 2's supporting
    direction since the press began, every hook (leg 2's too) staying on its rung: every foot
    moved by -along s_d in the body frame."""
    g = ClimbGait(make_controller("proposed", model))
    feet, support = g._tk.forward(q1.ravel().tolist())
    sx, sz = support[2 * LEG], support[2 * LEG + 1]
    moved = list(feet)
    for k in range(6):
        moved[3 * k] -= along * sx
        moved[3 * k + 2] -= along * sz
    q, _ = g._tk.inverse(moved, q1.ravel().tolist()[0::3], True)
    return np.array(q).reshape(q1.shape)


@pytest.mark.parametrize("press_ladder", [1.0, 0.0])
def test_a_press_that_pushes_the_body_is_read_against_the_holding_hooks(
    model: RobotModel, press_ladder: float
) -> None:
    """The hook pressed 5 mm onto the U's base and the body gave 2.5 mm (leg 3 pushing the body
    off the ladder from the centre rung): against the body the error rose only 2.5 mm, yet
    the holding feet moved with the body, so against them it is the whole 5 mm: a firm
    contact, and the proof across the U begins. Read against the body (press_ladder = 0) the
    contact gave way and the leg tries aside."""
    g, q1 = _pressed(model, press_ladder=press_ladder)
    pushed = _body_pushed_off(model, q1, 0.0025)
    events, _ = _run(g, lambda _: pushed, 1)
    gave_way = any(f"leg {LEG} met something that gave way" in e for e in events)
    assert gave_way == (not press_ladder)
    assert (g.move.wiggle == 1) == bool(press_ladder)
