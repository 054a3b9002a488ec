"""Scenarios on the simulated robot: the paper's lift with both controllers, falls, over-reach."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from asterisk_logs.cli import main
from asterisk_logs.controllers import ForceDistributionController, make_controller
from asterisk_logs.geometry import UPPER_LEGS, RobotModel
from asterisk_logs.kinematics import kinematics
from asterisk_logs.scenarios import Scenario, hold, make_scenario
from sim.backend import Truth
from sim.experiment import SimRun, _climb_summary, simulate
from sim.mjcf import Scene
from sim.servo import ServoModel

SUMMARY_KEYS = {
    "fell",
    "rise_m",
    "peak_E_mm",
    "peak_ez_mm",
    "sz_active_start",
    "sz_active_end",
    "peak_torque_Nm",
    "rtf",
}


@pytest.fixture(scope="module")
def lifts(model: RobotModel) -> dict[str, SimRun]:
    out = {}
    for name in ("proposed", "previous"):
        ctl = make_controller(name, model)
        out[name] = simulate(model, ctl, make_scenario("paper-lift", ctl, 0.3))
    return out


@pytest.mark.parametrize("name", ["proposed", "previous"])
def test_both_controllers_lift_one_rung_without_falling(
    lifts: dict[str, SimRun], name: str
) -> None:
    s = lifts[name].summary
    assert set(s) >= SUMMARY_KEYS
    assert s["fell"] is False and s["stop_reason"] is None
    assert s["rise_m"] == pytest.approx(0.3, abs=0.015)
    # every hook ends on its rung: upper legs 1, 5 on the upper rung, 3 on the lower one
    hooks = s["hooks_end"]
    assert hooks[1] == hooks[5] == 2 and hooks[3] == 1


def test_the_paper_s_support_pattern(lifts: dict[str, SimRun]) -> None:
    """IV-D: legs 1-5 carry z at the start; 2 and 4 drop out; 1, 3, 5 carry it at the end."""
    s = lifts["proposed"].summary
    assert s["sz_active_start"] == [1, 2, 3, 4, 5]
    assert {1, 3, 5} <= set(s["sz_active_end"]) and not {2, 4} & set(s["sz_active_end"])
    # E3 is the largest after the still phase (only leg 3 supports f_x2)
    e_still = s["E_end_of_still_mm"]
    assert int(np.argmax(e_still)) == 3


def test_the_proposed_method_spreads_the_load_better_than_the_previous(
    lifts: dict[str, SimRun],
) -> None:
    """Paper IV-E: peak E about 20 mm (proposed) against 45 mm (previous)."""
    assert max(lifts["proposed"].summary["peak_E_mm"]) < max(lifts["previous"].summary["peak_E_mm"])


def test_previous_method_supports_on_legs_1_3_5(lifts: dict[str, SimRun]) -> None:
    s = lifts["previous"].summary
    assert s["sz_active_start"] == s["sz_active_end"] == [1, 3, 5]


def test_a_lost_hold_ends_with_fell_and_the_time(model: RobotModel) -> None:
    class LetGo(ForceDistributionController):
        def x_command(self, m, s_x, p_ave_x):  # type: ignore[no-untyped-def]
            return m.p_dx - 0.01  # pull every hook off its rung

    run = simulate(model, LetGo(model), hold(3.0))
    s = run.summary
    assert s["fell"] is True and s["stop_reason"].startswith("fell")
    assert 0 < s["fell_at_s"] < 3.0 and s["ticks"] < 170


def test_out_of_reach_targets_are_clamped_and_flagged(model: RobotModel) -> None:
    """Asked to rise two rung spacings, the upper legs run out of reach: clamped, flagged, in
    range. (Leg 3 is flagged from the start: its start posture is 97 % stretched.)"""
    ctl = make_controller("proposed", model)
    scenario = Scenario("overreach", (0.0,) * 10 + (-0.002,) * 300, 10, 310)
    run = simulate(model, ctl, scenario)
    states = [e.state for e in run.log.events if e.state is not None]
    upper = [0, 1, 5]
    first = [s.tick for s in states if not s.reachable[upper].all()]
    assert first, "the upper legs never ran out of reach"
    # not before the body was commanded past the rung the upper legs hold (0.3 m)
    assert -sum(scenario.d_move[: first[0] + 1]) > 0.25
    assert all(states[-1].reachable[upper] == 0)
    k = kinematics(model)
    q_cmd = np.array([e.q_cmd for e in run.log.events])
    assert np.all((q_cmd >= k.q_min) & (q_cmd <= k.q_max))
    assert run.summary["unreachable_ticks"][1] > 0


def test_an_unreachable_start_is_a_clear_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sim", "paper-lift", "--l", "450"]) == 2
    err = capsys.readouterr().err
    assert "out of reach" in err and "Traceback" not in err


def test_runs_are_deterministic(model: RobotModel) -> None:
    a, b = (simulate(model, make_controller("proposed", model), hold(1.0)) for _ in range(2))
    assert all(
        x.state.identical(y.state)  # type: ignore[union-attr]
        for x, y in zip(a.log.events, b.log.events, strict=True)
    )
    assert a.truth[-1].body_pos.tobytes() == b.truth[-1].body_pos.tobytes()


def test_cli_sim_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sim", "hold", "--duration", "0.5", "--controller", "previous", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert set(s) >= SUMMARY_KEYS and s["controller"] == "previous" and s["ticks"] == 28


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["sim", "hold", "--set", "K9=1"], "unknown parameter"),
        (["sim", "hold", "--controller", "nope"], "nope"),
        (["sim", "hold", "--duration", "-1"], "duration"),
        (["sim", "paper-lift", "--duration", "inf"], "duration"),
        (["sim", "paper-lift", "--l", "5"], "rung spacing"),
    ],
)
def test_cli_sim_bad_input(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_settling_can_be_skipped(model: RobotModel) -> None:
    run = simulate(model, make_controller("proposed", model), hold(0.2), settle_s=0.0)
    assert run.summary["fell"] is False and run.summary["ticks"] == 11


def test_a_hook_beside_its_rung_is_not_seated(model: RobotModel) -> None:
    """The climb's hook check at a lift's start: touching the right rung is not enough, the
    rung must lie in the U (a prong's outside resting on it touches it too); a hook loose in
    its U's play holds its rung without touching it; a U must hold the right rung."""
    scene = Scene(model, ServoModel(model.stall_torque_nm))
    expected = [scene.lower_rung + 1 + (1 if leg in UPPER_LEGS else 0) for leg in range(6)]

    rung_z = scene.rung_heights_m()
    rungs = np.array([(model.ladder.body_distance_m, rung_z[k]) for k in expected])

    def truth(offsets: np.ndarray) -> Truth:
        """Each hook's U opens along -x (its base towards +x): along = x, across = z."""
        zero = np.zeros((6, 3))
        centre = rungs - offsets
        base = centre + np.array([0.01, 0.0])
        hooks = np.array(expected)
        return Truth(
            0, np.zeros(3), np.array([1.0, 0, 0, 0]), zero, hooks, 0.0, centre, base, np.zeros(6)
        )

    seated = np.tile([0.0025, 0.0], (6, 1))
    beside = seated.copy()
    beside[5] = [0.0, -0.021]
    states = [SimpleNamespace(phase=p) for p in (3, 4)]
    gait = SimpleNamespace(  # what a GaitController declares
        name="fake",
        stop_reason="done",
        roles=(),
        gait=None,
        params=None,
        rungs_climbed=1,
        drain_events=list,
    )
    good = _climb_summary(scene, gait, states, [truth(seated)] * 2)
    bad = _climb_summary(scene, gait, states, [truth(beside)] * 2)
    assert good["hooks_seated_right"] is True
    assert bad["hooks_seated_right"] is False
    assert bad["hook_checks"][0]["touching"] == expected
    assert bad["hook_checks"][0]["in_u"] == [True] * 5 + [False]
    assert bad["hook_checks"][0]["holding"] == [*expected[:5], -1]
    # Loose in its U's play (1 mm off the base, 1 mm across) and touching nothing: seated.
    loose = truth(np.tile([0.0015, 0.001], (6, 1)))
    loose.hook_rung[4] = -1
    assert _climb_summary(scene, gait, states, [loose] * 2)["hooks_seated_right"] is True
    # In a U, but of the rung below the one it should hold: not seated right.
    low = truth(seated)
    low.hook_centre[0, 1] -= scene.model.ladder.rung_spacing_m
    low.hook_base[0, 1] -= scene.model.ladder.rung_spacing_m
    check = _climb_summary(scene, gait, states, [low] * 2)
    assert check["hooks_seated_right"] is False
    assert check["hook_checks"][0]["holding"][0] == expected[0] - 1
