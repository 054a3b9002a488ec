"""The climbing gait in simulation: rungs climbed, hooks on the right rungs (simulator truth),
servo saturation, determinism; the climb criteria for both controllers, nominal and perturbed
worlds, and the same outcome on two BLAS kernels."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from typing import Any

import numpy as np
import pytest

from asterisk_logs.controllers import make_controller
from asterisk_logs.geometry import RobotModel
from asterisk_logs.scenarios import prepare
from sim.experiment import SimRun, simulate


def _climb(
    model: RobotModel,
    controller: str,
    rungs: int,
    spacing_m: float = 0.3,
    *,
    realistic: bool = False,
    overrides: dict[str, str] | None = None,
    gait: dict[str, str] | None = None,
    seed: int | None = None,
) -> SimRun:
    m = model.with_ladder(rung_spacing_m=spacing_m)
    ctl = make_controller(controller, m, overrides or {})
    scenario, runner = prepare("climb", ctl, spacing_m, rungs=rungs, gait_overrides=gait)
    return simulate(m, runner, scenario, realistic=realistic, seed=seed)


def _criteria(s: dict[str, Any], rungs: int, spacing_m: float) -> None:
    assert not s["fell"], s["stop_reason"]
    assert s["gait_stop"] == "done"
    assert s["rungs_climbed"] == rungs
    assert s["rise_m"] == pytest.approx(rungs * spacing_m, abs=0.02)
    assert s["hooks_seated_right"] is True, s["hook_checks"]


@pytest.fixture(scope="module")
def two_rungs(model: RobotModel) -> SimRun:
    return _climb(model, "proposed", 2)


def test_two_rungs_with_the_proposed_method(two_rungs: SimRun) -> None:
    """The lift, every leg moved to its next rung (checked against truth), the next lift."""
    s = two_rungs.summary
    _criteria(s, 2, 0.3)
    assert len(s["hook_checks"]) == 1  # before the second lift
    assert s["saturated_servo_max_fraction"] <= 0.05
    phases = {e.state.phase for e in two_rungs.log.events if e.state is not None}
    assert phases == {0, 1, 2, 3, 4}  # hold, the three pairs, lift


def test_the_climb_is_deterministic(model: RobotModel, two_rungs: SimRun) -> None:
    again = _climb(model, "proposed", 2)
    a = np.array([e.state.values for e in two_rungs.log.events if e.state is not None])
    b = np.array([e.state.values for e in again.log.events if e.state is not None])
    assert a.shape == b.shape and a.tobytes() == b.tobytes()
    roles_a = [e.state.role for e in two_rungs.log.events if e.state is not None]
    roles_b = [e.state.role for e in again.log.events if e.state is not None]
    assert roles_a == roles_b


#: Climbs that meet the criteria on two BLAS kernels (OPENBLAS_CORETYPE Haswell and
#: Sandybridge, benchmarks/robustness.py; the runs differ between the kernels, the verdicts not).
#: 350 mm (proposed, realistic) needs the roll prior centred on the last six-hook roll.
ROBUST_CLIMBS = [
    ("proposed", 0.35, True, None),
    ("proposed", 0.25, False, None),
    ("proposed", 0.30, False, None),
    ("previous-text", 0.25, False, None),
    ("previous-text", 0.32, False, None),
    ("proposed", 0.285, True, None),
    ("previous-text", 0.27, True, None),
    ("proposed", 0.30, True, 4),
    ("previous-text", 0.30, True, 4),
]


@pytest.mark.slow
@pytest.mark.parametrize(("controller", "spacing_m", "realistic", "seed"), ROBUST_CLIMBS)
def test_three_rungs(
    model: RobotModel, controller: str, spacing_m: float, realistic: bool, seed: int | None
) -> None:
    """The criteria: 3 rungs without falling, every hook seated in its U on the right rung
    (truth), no servo at stall for more than 5 % of the climb; nominal and perturbed worlds."""
    s = _climb(model, controller, 3, spacing_m, realistic=realistic, seed=seed).summary
    _criteria(s, 3, spacing_m)
    assert s["saturated_servo_max_fraction"] <= 0.05
    assert s["servo"] == ("realistic" if realistic else "ideal")
    assert (s["perturbation"] is None) == (seed is None)


@pytest.mark.slow
def test_the_printed_eq11_saturates_the_mid_lower_leg(model: RobotModel) -> None:
    """The previous method with eq. (11)'s printed tracking-error term (its default) leaves
    leg 3 carrying the robot after each lift: with the gait holding its commands as they are
    (servo_spare 0) it still climbs, but leg 3's J3 is at stall torque for more than 10 % of
    the climb; the servo spare gives way to it (docs/gait.md). The text's reading
    (previous-text) shares the load and climbs with no servo at stall."""
    s = _climb(model, "previous", 3, gait={"servo_spare": "0"}).summary
    _criteria(s, 3, 0.3)
    assert s["saturated_servo_max_fraction"] > 0.10
    s = _climb(model, "previous", 3).summary
    _criteria(s, 3, 0.3)
    assert s["saturated_servo_max_fraction"] <= 0.05


@pytest.mark.slow
def test_two_lifts_of_340_mm_with_the_proposed_method(model: RobotModel) -> None:
    """What the proposed method reaches at 340 mm: two full lifts with every hook seated, and
    no servo at stall. After the first lift legs 2 and 4 pull their rung against leg 3: they
    let go of that load (squeeze_error), and a holding servo past 0.85 of its stall error
    gives way (servo_spare), each enough on its own; without both, leg 3's J3 sits at stall
    and leg 2 is caught on its rung (docs/gait.md#holding)."""
    s = _climb(model, "proposed", 2, 0.34).summary
    _criteria(s, 2, 0.34)
    assert s["saturated_servo_max_fraction"] <= 0.05
    spare = _climb(model, "proposed", 2, 0.34, gait={"squeeze_error": "0"}).summary
    _criteria(spare, 2, 0.34)
    assert spare["saturated_servo_max_fraction"] <= 0.05
    old = _climb(model, "proposed", 2, 0.34, gait={"squeeze_error": "0", "servo_spare": "0"})
    assert old.summary["saturated_servo_max_fraction"] > 0.15  # leg 3's J3 at stall


@pytest.mark.slow
def test_a_holding_servo_gives_way_short_of_its_stall(model: RobotModel) -> None:
    """Proposed at 350 mm (ideal servos): while leg 0 is off its rung, leg 3's J3 alone carries
    the weight; without servo_spare it sits at stall for more than 15 % of the climb, with it
    the climb meets the criteria (docs/gait.md#holding)."""
    old = _climb(model, "proposed", 3, 0.35, gait={"servo_spare": "0"}).summary
    assert old["saturated_servo_max_fraction"] > 0.15
    s = _climb(model, "proposed", 3, 0.35).summary
    _criteria(s, 3, 0.35)
    assert s["saturated_servo_max_fraction"] <= 0.05


@pytest.mark.slow
def test_the_holding_legs_turn_the_body_back_for_an_unhook(model: RobotModel) -> None:
    """Previous-text at 345 mm (ideal servos): the body yaws about 8 deg while leg 5 moves, and
    without pose_yaw leg 4's U binds its rung on every unhooking try; with it the climb meets
    the criteria (docs/gait.md#holding)."""
    old = _climb(model, "previous-text", 3, 0.345, gait={"pose_yaw": "0"}).summary
    assert old["gait_stop"] == "gait fault: leg 4 caught on its rung while unhooking, on every try"
    s = _climb(model, "previous-text", 3, 0.345).summary
    _criteria(s, 3, 0.345)
    assert s["saturated_servo_max_fraction"] <= 0.05


@pytest.mark.slow
def test_the_height_law_lifts_the_body_for_a_lower_legs_reach(model: RobotModel) -> None:
    """Proposed at 300 mm in perturbed world 18 (realistic servos): when leg 3 lets go of its
    rung in the third cycle the body sags, and the holding legs whose U points up are past r:
    with the presses stopped at r leg 3's next rung stays out of reach; with reach_press the
    height law presses past r while the swing waits, and the climb meets the criteria
    (docs/gait.md#holding). Both verdicts hold on both BLAS kernels of the campaign."""
    old = _climb(model, "proposed", 3, realistic=True, seed=18, gait={"reach_press": "0"})
    assert old.summary["gait_stop"] == "gait fault: leg 3: the next rung stays out of reach"
    s = _climb(model, "proposed", 3, realistic=True, seed=18).summary
    _criteria(s, 3, 0.3)
    assert s["saturated_servo_max_fraction"] <= 0.05


@pytest.mark.slow
def test_a_swing_is_searched_where_no_corner_path_reaches(model: RobotModel) -> None:
    """Previous-text at 300 mm (ideal servos): the body pitches towards the ladder, and every
    vertical pass in front of the rungs runs through the hole in leg 0's reach by its J1; the
    searched path climbs on (path_search, docs/gait.md#moving-a-leg)."""
    corner = _climb(model, "previous-text", 3, 0.30, gait={"path_search": "0"}).summary
    assert corner["gait_stop"] == "gait fault: leg 0: no swing path to the next rung within reach"
    s = _climb(model, "previous-text", 3, 0.30).summary
    _criteria(s, 3, 0.30)
    assert s["saturated_servo_max_fraction"] <= 0.05


def test_sim_climb_cli_prints_the_summary(capsys: pytest.CaptureFixture[str]) -> None:
    from asterisk_logs.cli import main  # noqa: PLC0415

    assert main(["sim", "climb", "--rungs", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("fell", "rungs_climbed", "rise_m", "peak_torque_Nm", "rtf"):
        assert key in out
    assert out["rungs_climbed"] == 1 and not out["fell"]
    assert main(["sim", "climb", "--rungs", "0"]) == 2
    assert "rungs" in capsys.readouterr().err
    assert main(["sim", "climb", "--set", "swing_speed=fast"]) == 2
    assert "swing_speed" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86 BLAS kernels")
def test_a_climbs_outcome_does_not_hang_on_the_blas_kernel() -> None:
    """Two OpenBLAS kernels round numpy's products differently in the last bits; the climb
    (ideal servos) must come out the same on both: verdict, rungs, rise to 1 mm."""

    def climb(kernel: str) -> dict[str, Any]:
        env = {**os.environ, "OPENBLAS_CORETYPE": kernel}
        cmd = [sys.executable, "-m", "asterisk_logs", "sim", "climb", "--rungs", "2", "--json"]
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600, check=False)
        assert out.returncode == 0, out.stderr
        result: dict[str, Any] = json.loads(out.stdout)
        return result

    a, b = climb("Haswell"), climb("Sandybridge")
    for s in (a, b):
        _criteria(s, 2, 0.3)
    assert a["rise_m"] == pytest.approx(b["rise_m"], abs=0.001)
