"""The climbing gait's pieces without physics: ladder estimate, swing paths, workspace window,
parameters, and the scenario wiring."""

from __future__ import annotations

import itertools
import math
import re

import numpy as np
import pytest

from asterisk_logs.analysis.lift import lift_postures
from asterisk_logs.controllers import make_controller
from asterisk_logs.errors import ParameterError
from asterisk_logs.gait.climb import PHASES, ROLES, ClimbGait, GaitParams
from asterisk_logs.gait.holding import HoldLaw
from asterisk_logs.gait.params import lift_schedule
from asterisk_logs.gait.planning import Planner
from asterisk_logs.gait.swing import LadderEstimate, sample_path, swing_waypoints
from asterisk_logs.gait.workspace import crossover_window
from asterisk_logs.geometry import UPPER_LEGS, RobotModel
from asterisk_logs.kinematics import Kinematics
from asterisk_logs.phases import GaitPhase, LegRole
from asterisk_logs.scenarios import SCENARIOS, prepare


def test_the_gait_keeps_the_roll_the_six_hooks_show(model: RobotModel) -> None:
    """Each sample on which every hook holds, the gait notes the roll of the ladder they show;
    while a leg is off its rung that roll is the estimate's prior, so the unloaded hooks (which
    barely fix the roll) keep it."""
    g = _holding(model, seat_travel=0.0)
    q1 = lift_postures(model, 2).q[1]
    feet, support = g._tk.forward(q1.ravel().tolist())
    e = [0.0] * 18  # every hook unloaded: the entries weigh little against the prior
    g.cycle.roll = -0.1
    assert g.plan.ladder(feet, e, support, 5).z_y == pytest.approx(-0.1, abs=0.02)
    g.cycle.roll = 0.0
    assert g.plan.ladder(feet, e, support, 5).z_y == pytest.approx(0.0, abs=0.02)
    g.cycle.roll = 0.05
    g.cycle.role[5] = LegRole.SWING
    g.step(q1)
    assert g.cycle.roll == 0.05  # a leg off its rung: noted roll unchanged
    g.cycle.role[5] = LegRole.STANCE
    e = [a - b for a, b in zip(g.cycle.p_d, feet, strict=True)]  # the errors step will see
    noted = g.plan.ladder(feet, e, support, -1).z_y  # the fit, its prior at the noted 0.05
    g.cycle.roll = 0.0
    square = g.plan.ladder(feet, e, support, -1).z_y  # the same fit with its prior at 0
    g.cycle.roll = 0.05
    g.step(q1)
    assert g.cycle.roll == noted and noted != square
    assert 0.0 <= g.cycle.roll < 0.05  # towards the square posture's 0, as its hooks show


def _min_distance(points: list[tuple[float, float]], rung: tuple[float, float]) -> float:
    return min(math.dist(p, rung) for p in points)


@pytest.mark.parametrize("leg", range(6))
def test_swing_paths_pass_the_rungs_clear_and_stay_in_reach(
    model: RobotModel, kin: Kinematics, leg: int
) -> None:
    """From the end of a lift to the start of the next, at the nominal posture."""
    post = lift_postures(model, 2)
    end, start = kin.forward(post.q[1]), kin.forward(post.q[0])
    s_end, s_start = kin.supporting_direction(post.q[1]), kin.supporting_direction(post.q[0])
    old = (end[leg, 0], end[leg, 2])
    new = (start[leg, 0], start[leg, 2])
    c = 0.021  # the gait's smallest clearance
    ex = (old[0] + c * s_end[leg, 0], old[1] + c * s_end[leg, 1])
    ap = (new[0] + c * s_start[leg, 0], new[1] + c * s_start[leg, 1])
    pts = swing_waypoints(ex, ap, (old, new), 0.5 * (old[1] + new[1]), 0.036)
    assert pts[0] == ex and pts[-1] == ap
    path = sample_path(pts, 0.002)
    # The hook's prongs reach 15 mm from its centre, the rung 6.35 mm: 21 mm keeps them apart.
    assert _min_distance(path, old) >= c - 1e-9
    assert _min_distance(path, new) >= c - 1e-9
    targets = np.repeat(end[None], len(path), axis=0)
    targets[:, leg, 0] = [p[0] for p in path]
    targets[:, leg, 2] = [p[1] for p in path]
    assert kin.inverse(targets).reachable[:, leg].all()


def test_sample_path_spacing_and_ends() -> None:
    pts = sample_path([(0.0, 0.0), (0.1, 0.0), (0.1, 0.05)], 0.01)
    assert pts[0] == (0.0, 0.0) and pts[-1] == pytest.approx((0.1, 0.05))
    steps = [math.dist(a, b) for a, b in itertools.pairwise(pts)]
    assert max(steps) <= 0.01 + 1e-12
    with pytest.raises(ValueError, match="positive"):
        sample_path(pts, 0.0)


def test_workspace_window_of_the_packaged_geometry(model: RobotModel) -> None:
    lo, hi = crossover_window(model, 0.021)
    assert lo < 0.0 < hi and hi - lo >= 0.004  # a few mm around the body centre (Fig. 3)
    far = model.with_ladder(body_distance_m=0.2)  # the legs cannot cross at 200 mm
    with pytest.raises(ParameterError, match="cannot both work"):
        crossover_window(far, 0.021)


def test_gait_parameters_are_validated_and_overridable() -> None:
    with pytest.raises(ParameterError, match="whole number"):
        GaitParams(rungs=0)
    with pytest.raises(ParameterError, match="min_clearance"):
        GaitParams(min_clearance=0.05)
    with pytest.raises(ParameterError, match=r"press_still = 2\.5"):
        GaitParams(press_still=2.5)
    assert GaitParams().with_overrides({"swing_speed": "0.1"}).swing_speed == 0.1
    assert all(d["unit"] and d["source"] for d in GaitParams().describe())


def test_lift_schedule_rises_one_spacing() -> None:
    g = GaitParams()
    sched = lift_schedule(0.3, -0.001, g)
    assert -math.fsum(sched) == pytest.approx(0.3)
    assert sched[: int(g.still_ticks)] == (0.0,) * int(g.still_ticks)


def test_climb_scenario_wraps_the_controller(model: RobotModel) -> None:
    assert "climb" in SCENARIOS
    ctl = make_controller("previous", model)
    scenario, runner = prepare("climb", ctl, 0.3, rungs=2, gait_overrides={"swing_speed": "0.1"})
    assert isinstance(runner, ClimbGait) and runner.inner is ctl
    assert runner.gait.rungs == 2 and runner.gait.swing_speed == 0.1
    assert scenario.phases == PHASES and scenario.rungs == 2
    # The previous method's reference moves at 0.067 m/s (paper IV-E.2).
    assert min(runner.lift_schedule) == pytest.approx(-0.067 * 0.0176)
    with pytest.raises(ParameterError, match="rungs"):
        prepare("climb", ctl, 0.3, rungs=0)


def test_gait_starts_with_the_lift_and_records_phase_and_roles(model: RobotModel) -> None:
    gait = ClimbGait(make_controller("proposed", model))
    q0 = lift_postures(model, 2).q[0]
    gait.reset(q0)
    q = gait.step(q0)
    st = gait.state
    assert PHASES[st.phase] == "lift" and st.role == (0,) * 6 and ROLES[0] == "stance"
    assert q.shape == (6, 3) and gait.rungs_climbed == 0 and gait.stop_reason is None
    assert not hasattr(gait, "restore")  # its memory is more than one logged record
    assert set(UPPER_LEGS) == {0, 1, 5}


def _swinging_leg_struck(model: RobotModel, strikes: int) -> ClimbGait:
    """A gait whose leg 1 swings in phase 2 and whose foot lags its command by 10 mm."""
    gait = ClimbGait(make_controller("proposed", model))
    q0 = lift_postures(model, 2).q[0]
    gait.reset(q0)
    gait.step(q0)  # the first record
    gait.cycle.phase = GaitPhase.LEFT
    gait.cycle.role[1] = LegRole.SWING
    gait.move.path = [(gait.cycle.p_d[3], gait.cycle.p_d[5])] * 50
    gait.move.strikes = strikes
    gait.cycle.p_d[3] += 0.010
    gait.step(q0)
    return gait


def test_a_struck_swing_stops_at_the_foot_and_plans_again(model: RobotModel) -> None:
    gait = _swinging_leg_struck(model, 0)
    assert gait.stop_reason is None
    assert any("leg 1 struck something while swinging" in e for e in gait.drain_events())
    measured = gait._tk.feet(lift_postures(model, 2).q[0].ravel().tolist())
    assert gait.move.replan and gait.move.path == [] and gait.move.strikes == 1
    assert gait.state.p_d[1, 0] == pytest.approx(measured[3], abs=1e-9)  # no longer pushing
    assert gait.state.p_d[1, 2] == pytest.approx(measured[5], abs=1e-9)


def test_the_third_strike_of_a_swing_stops_the_gait(model: RobotModel) -> None:
    gait = _swinging_leg_struck(model, 2)
    assert gait.stop_reason is not None and "struck something while swinging" in gait.stop_reason


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_caught_unhook_tries_the_side_its_error_points_to(model: RobotModel, side: float) -> None:
    """Caught (E > 8 mm): the error across the U names the side the rung holds the hook from;
    the next try leaves with the U shifted that way by its play."""
    gait = ClimbGait(make_controller("proposed", model))
    q0 = lift_postures(model, 2).q[0]
    gait.reset(q0)
    gait.step(q0)
    gait.cycle.phase = GaitPhase.LEFT
    gait.cycle.role[1] = LegRole.UNHOOK
    gait.move.sub_tick = 100  # past the settling samples
    _, support = gait._tk.forward(q0.ravel().tolist())
    sx, sz = support[2], support[3]
    gait.cycle.p_d[3] += side * 0.010 * -sz  # 10 mm across the U (direction (-s_dz, s_dx))
    gait.cycle.p_d[5] += side * 0.010 * sx
    gait.step(q0)
    assert gait.stop_reason is None and gait.move.backing and gait.move.catch_side == side
    assert any("leg 1 caught on its rung: backs in, tries aside" in e for e in gait.events)


def _holding(model: RobotModel, **gait: float) -> ClimbGait:
    """A gait at the first sample of phase 1 after a lift, every hook unloaded (E = 0)."""
    g = ClimbGait(make_controller("proposed", model), GaitParams().with_overrides(gait))
    q1 = lift_postures(model, 2).q[1]
    g.reset(q1)
    g.step(q1)  # the first record
    g.cycle.enter(GaitPhase.HOLD)
    return g


def test_phase_1_presses_each_unloaded_hook_onto_its_base(model: RobotModel) -> None:
    """Each foot moves against its supporting direction until the error along it rises by
    seat_error (the rung holds it: here the measured posture stays put), then holds."""
    g = _holding(model)
    q1 = lift_postures(model, 2).q[1]
    feet, support = g._tk.forward(q1.ravel().tolist())
    pressed: list[str] = []
    for _ in range(20):
        g.step(q1)
        pressed += [e for e in g.drain_events() if "pressed onto its rung" in e]
        if pressed:
            break
    assert len(pressed) == 6 and not g.cycle.reseat and not g.cycle.seating
    for leg in range(6):
        i = 3 * leg
        sx, sz = support[2 * leg], support[2 * leg + 1]
        moved = (g.cycle.p_d[i] - feet[i], g.cycle.p_d[i + 2] - feet[i + 2])
        along = -(moved[0] * sx + moved[1] * sz)  # towards the U's base
        assert g.gait.seat_error < along < g.gait.seat_error + 0.002
        assert abs(moved[0] * -sz + moved[1] * sx) < 1e-4  # not across (the height law: 0.02 mm)


def test_a_hook_that_meets_no_rung_is_hooked_again(model: RobotModel) -> None:
    """Feet that follow their commands met nothing within seat_travel: the legs go back onto
    their own rungs one at a time (unload first), the rung count unchanged."""
    g = _holding(model)
    rungs = list(g.cycle.rung)
    for _ in range(40):
        if g.cycle.reseat:
            break
        g.step(g.state.q_cmd)  # the feet follow: no rung
    events = g.drain_events()
    assert (
        sum(bool(re.search(r"met no rung within 1[23] mm: hooks it again", e)) for e in events) == 6
    )
    assert g.cycle.reseat == [0, 1, 2, 3, 4, 5]
    g.step(g.state.q_cmd)
    assert (
        g.cycle.role[0] == ROLES.index("unload")
        and g.plan.rungs_up(0) == 0
        and g.plan.rungs_up(1) == 1
    )
    assert g.cycle.rung == rungs and PHASES[g.phase] == "hold"
    quiet = _holding(model, seat_travel=0.0)  # no presses: straight on to phase 2
    for _ in range(40):
        quiet.step(quiet.state.q_cmd)
    assert PHASES[quiet.phase] == "left"
    assert not any("pressed onto" in e or "met no rung" in e for e in quiet.events)


@pytest.mark.parametrize("press_still", [5.0, 0.0])
def test_a_press_is_proven_standing_still_not_by_a_lagging_foot(
    model: RobotModel, press_still: float
) -> None:
    """Feet that follow their commands 5 samples late (3.5 mm behind at the approach speed,
    more than seat_error) meet nothing: standing still, each catches up and presses on, until
    seat_travel (hooked again). Without the proof the lag reads as six rungs met."""
    g = _holding(model, press_still=press_still)
    late = [lift_postures(model, 2).q[1]] * 5
    for _ in range(80):
        if g.cycle.reseat or (not g.cycle.seating and g.cycle.phase_tick > 0):
            break
        late.append(g.state.q_cmd.copy())
        g.step(late.pop(0))
    events = g.drain_events()
    pressed = sum("pressed onto its rung" in e for e in events)
    assert (pressed, len(g.cycle.reseat)) == ((0, 6) if press_still else (6, 0))


@pytest.mark.parametrize("free_travel", [0.005, 0.0])
def test_the_hold_law_moves_an_unloaded_foot_only_through_its_play(
    model: RobotModel, free_travel: float
) -> None:
    """A foot without load moves only its hook: the height law stops it after free_travel
    (0: no limit, the old behaviour, which walked a loose hook 65 mm off its rung)."""
    g = _holding(model, free_travel=free_travel, seat_travel=0.0)
    q1 = lift_postures(model, 2).q[1].ravel().tolist()
    feet, support = g._tk.forward(q1)
    feet = [f + 0.010 if k % 3 == 2 else f for k, f in enumerate(feet)]  # rungs 10 mm high
    g.cycle.p_d = list(feet)
    for _ in range(200):
        g.hold.regulate(feet, support, [0.0] * 18)
    moved = max(abs(a - b) for a, b in zip(g.cycle.p_d, feet, strict=True))
    if free_travel > 0:
        assert free_travel <= moved < free_travel + 0.001
    else:
        assert moved > 0.050


def test_the_distance_law_moves_a_foot_no_faster_than_an_approach(model: RobotModel) -> None:
    """Eq. (8) with the body 25 mm nearer the ladder than d, as after an approach paused the
    law: each foot that pushes in x moves at most one approach step per sample (K1x alone
    would move it 2.5 mm at once and shove the body through the hooks that hold it)."""
    g = _holding(model, free_travel=0.0, seat_travel=0.0)
    q1 = lift_postures(model, 2).q[1].ravel().tolist()
    feet, support = g._tk.forward(q1)
    d = model.ladder.body_distance_m
    feet = [d - 0.025 if k % 3 == 0 else f for k, f in enumerate(feet)]
    g.cycle.p_d = list(feet)
    step = g.plan.approach_step
    for n in range(1, 6):
        g.hold.regulate(feet, support, [0.0] * 18)
        moved = [abs(g.cycle.p_d[3 * leg] - feet[3 * leg]) for leg in range(6)]
        assert max(moved) == pytest.approx(n * step, rel=1e-9)  # the law acts, at that pace


def test_a_hook_put_back_on_its_rung_rests_where_it_seated(model: RobotModel) -> None:
    """The end of a reseat: the guarded approach of leg 2 meets the U's base (pressed 5 mm,
    held). Its rung count and the pair counter stay, its command goes to its measured foot (no
    press, no internal force), and phase 2 follows."""
    from asterisk_logs.gait.params import PRESS_TICKS  # noqa: PLC0415

    g = _holding(model, seat_travel=0.0, seat_wiggle=0.0)  # the proof: test_gait_seat.py
    q1 = lift_postures(model, 2).q[1]
    feet, support = g._tk.forward(q1.ravel().tolist())
    g.step(q1)  # the first sample of phase 1
    leg, i = 2, 6
    sx, sz = support[4], support[5]
    g.cycle.reseat = [leg]
    g.cycle.role[leg] = LegRole.APPROACH
    g.move.approach_dir = (sx, sz)
    g.move.sub_tick, g.move.s, g.move.baseline, g.move.press = 100, 0.0, 0.0, PRESS_TICKS
    g.cycle.p_d[i] = feet[i] - 0.005 * sx  # pressed 5 mm onto the base
    g.cycle.p_d[i + 2] = feet[i + 2] - 0.005 * sz
    g.move.press_across = (g.cycle.p_d[i] - feet[i]) * -sz + (g.cycle.p_d[i + 2] - feet[i + 2]) * sx
    e = [a - b for a, b in zip(g.cycle.p_d, feet, strict=True)]
    g.move.press_holders = g.cycle.holders_foot(e, leg)
    g.cycle.q_cmd, _ = g._tk.inverse(
        list(g.cycle.p_d), g.cycle.q_cmd[0::3]
    )  # the servos hold the press
    rungs = list(g.cycle.rung)
    g.step(q1)
    assert any(f"leg {leg} seated on rung -1" in e for e in g.drain_events())
    assert (
        g.cycle.reseat == [] and g.cycle.role[leg] == ROLES.index("stance") and g.cycle.pair_at == 0
    )
    assert g.cycle.rung == rungs
    # At its foot (the height law may have moved it 0.3 mm since): not pressing 5 mm.
    assert math.hypot(g.cycle.p_d[i] - feet[i], g.cycle.p_d[i + 2] - feet[i + 2]) < 0.001
    for _ in range(40):
        g.step(q1)
    assert PHASES[g.phase] == "left"


def test_a_fault_in_phase_1_stops_the_gait_there(model: RobotModel) -> None:
    g = _holding(model)
    while len(g.cycle.reseat) < 6:  # the feet follow their commands: every hook met nothing
        g.step(g.state.q_cmd)
    g.cycle.fault("test")
    for _ in range(40):
        g.step(g.state.q_cmd)
    assert PHASES[g.phase] == "hold" and g.cycle.reseat == [] and not g.cycle.seating


@pytest.mark.parametrize("squeeze_error", [0.003, 0.0])
def test_a_leg_that_pulls_its_rung_against_the_carrier_lets_go(
    model: RobotModel, squeeze_error: float
) -> None:
    """At the start of phase 1 a holding leg that cannot carry the weight (s_d within 60 deg
    of downwards) with 4 mm of error (> squeeze_error) lets its load go to release_error and
    stays there; leg 3, loaded as much but carrying the weight, is not relieved (0: never)."""
    g = _holding(model, seat_travel=0.0, squeeze_error=squeeze_error)
    q1 = lift_postures(model, 2).q[1]
    feet, support = g._tk.forward(q1.ravel().tolist())
    down = [leg for leg in range(6) if support[2 * leg + 1] <= -0.5]
    assert down == [2, 4]  # in this posture
    g.cycle.p_d = list(feet)
    for leg in (*down, 3):  # each presses its rung towards its U's base, 4 mm
        g.cycle.p_d[3 * leg] -= 0.004 * support[2 * leg]
        g.cycle.p_d[3 * leg + 2] -= 0.004 * support[2 * leg + 1]
    for _ in range(80):
        g.step(q1)
    events = g.drain_events()

    def error(leg: int) -> float:
        return math.hypot(
            g.cycle.p_d[3 * leg] - feet[3 * leg], g.cycle.p_d[3 * leg + 2] - feet[3 * leg + 2]
        )

    assert error(3) > 0.0035  # leg 3 carries the weight (s_d upwards): never relieved
    if squeeze_error > 0:
        assert g.cycle.squeezers == {2, 4}
        assert any("legs 2, 4 pull their rung against its carrier: let go" in e for e in events)
        release = g.gait.release_error
        assert all(release - 0.0005 < error(leg) <= release for leg in down)
    else:
        assert not g.cycle.squeezers and not any("let go" in e for e in events)
        assert all(error(leg) > 0.0035 for leg in down)


def test_a_relieved_leg_rejoins_the_hold_law_when_it_moves(model: RobotModel) -> None:
    """A squeezer stops being one when its transfer starts (it unloads anyway); squeeze_error
    must be 0 or at least release_error (a relieved leg lets go down to release_error)."""
    g = _holding(model, seat_travel=0.0)
    q1 = lift_postures(model, 2).q[1].ravel().tolist()
    feet, support = g._tk.forward(q1)
    g.cycle.squeezers = {1, 2}
    g.mover.move_leg(1, feet, support, [0.0] * 18)
    assert g.cycle.squeezers == {2} and g.cycle.role[1] == ROLES.index("unload")
    with pytest.raises(ParameterError, match="squeeze_error"):
        GaitParams(squeeze_error=0.001)


@pytest.mark.parametrize(("reach_press", "waited"), [(1.0, True), (1.0, False), (0.0, True)])
def test_the_height_law_presses_past_r_only_in_a_swing_that_waited_for_reach(
    model: RobotModel, monkeypatch: pytest.MonkeyPatch, reach_press: float, waited: bool
) -> None:
    """Leg 2 swings, the rungs 10 mm high and every holding leg 25 mm of error deep, past the
    paper's r: the holding leg whose U points up (leg 3, at the lift's end posture) moves its
    foot down by hold_gain_z x the sag, and the one whose U points down (4) lets 5 % of its
    error go, only if leg 2's swing had to wait for its rung to come into reach
    (reach_press); otherwise no foot moves (r)."""
    g = _holding(model, reach_press=reach_press, seat_travel=0.0, squeeze_error=0.0, pose_yaw=0.0)
    q1 = lift_postures(model, 2).q[1].ravel().tolist()
    feet, support = g._tk.forward(q1)
    ladder = LadderEstimate(feet[0], 0.0, 0.0, feet[2] + 0.010, 0.0, 1.0, 0.3)
    monkeypatch.setattr(Planner, "ladder", lambda *_: ladder)
    monkeypatch.setattr(HoldLaw, "hold_height", lambda _: feet[2])
    g.cycle.p_d = list(feet)
    g.cycle.role[2] = LegRole.SWING
    g.move.reach_wait = waited
    e = [-0.025 if k % 3 == 2 else 0.0 for k in range(18)]
    g.hold.regulate(feet, support, e)
    up = [leg for leg in range(6) if leg != 2 and support[2 * leg + 1] >= 0.5]
    assert up == [3]  # at the lift's end only leg 3's U points up
    down = [leg for leg in range(6) if leg != 2 and support[2 * leg + 1] <= -0.5]
    assert down == [4]
    on = bool(reach_press and waited)
    for leg in (0, 1, 3, 4, 5):
        moved = g.cycle.p_d[3 * leg + 2] - feet[3 * leg + 2]
        want = 0.0
        if on and leg in up:
            want = -g.gait.hold_gain_z * 0.010
        elif on and leg in down:
            want = 0.05 * 0.025  # RELIEF_GAIN of the error, towards the measured foot
        assert moved == pytest.approx(want, abs=1e-12), leg


def test_a_swing_that_waits_for_its_rung_says_so_to_the_height_law(model: RobotModel) -> None:
    """The wait for a rung out of reach sets the flag; the next leg's move clears it; logs
    before it ran without it."""
    g = _holding(model)
    q1 = lift_postures(model, 2).q[1].ravel().tolist()
    feet, support = g._tk.forward(q1)
    g.cycle.p_d = list(feet)
    far = LadderEstimate(feet[9] + 0.5, 0.0, 0.0, feet[11], 0.0, 1.0, 0.3)  # 0.5 m out
    g.plan.ladder = lambda *_: far  # type: ignore[method-assign]  # a test double
    g.plan.plan_swing(3, feet, [0.0] * 18, support)
    assert g.move.reach_wait and g.move.replan and g.cycle.role[3] == LegRole.SWING
    g.cycle.role[0] = LegRole.STANCE
    g.mover.move_leg(0, feet, support, [0.0] * 18)
    assert not g.move.reach_wait
    assert GaitParams.legacy["reach_press"] == 0.0
    assert GaitParams().reach_press == 1.0
