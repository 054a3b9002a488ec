"""The seeded perturbation of the simulated world: its draws, the scene it builds, and runs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from asterisk_logs.controllers import make_controller
from asterisk_logs.errors import ParameterError
from asterisk_logs.geometry import UPPER_LEGS, RobotModel
from asterisk_logs.kinematics import kinematics
from asterisk_logs.scenarios import prepare
from sim.backend import SimBackend
from sim.experiment import simulate
from sim.mjcf import Scene, scene_for, to_mjcf
from sim.perturb import BOUNDS, Perturbation, draw
from sim.servo import ServoModel


def _scene(model: RobotModel, seed: int | None, realistic: bool = False) -> Scene:
    world = None if seed is None else draw(seed, 4)
    return scene_for(model, ServoModel(model.stall_torque_nm, realistic=realistic), 1, world)


@pytest.mark.parametrize("seed", [1, 2, 17, 123456])
def test_a_seed_draws_the_same_world_within_its_bounds(seed: int) -> None:
    a, b = draw(seed, 7), draw(seed, 7)
    assert a == b
    assert a != draw(seed + 1, 7)
    assert max(map(abs, a.rung_dz_m + a.rung_dx_m)) <= BOUNDS.rung_m
    assert abs(a.ladder_yaw_rad) <= BOUNDS.ladder_rad >= abs(a.ladder_pitch_rad)
    assert abs(a.mass_scale - 1.0) <= BOUNDS.mass
    assert all(abs(c - 1.0) <= BOUNDS.compliance for c in a.compliance_scale)
    assert max(map(abs, a.start_offset_rad)) <= BOUNDS.start_rad
    assert Perturbation.from_dict(json.loads(a.to_json())) == a


@pytest.mark.parametrize("seed", [0, -1, True, 1.5])
def test_a_seed_below_one_is_refused(seed: object) -> None:
    with pytest.raises(ParameterError, match="seed"):
        draw(seed, 4)  # type: ignore[arg-type]


def test_a_malformed_record_is_refused() -> None:
    record = draw(3, 4).to_dict()
    with pytest.raises(ParameterError, match="fields"):
        Perturbation.from_dict({k: v for k, v in record.items() if k != "mass_scale"})
    with pytest.raises(ParameterError, match="malformed"):
        Perturbation.from_dict(record | {"rung_dz_m": "abc"})
    with pytest.raises(ParameterError, match="finite"):
        Perturbation.from_dict(record | {"ladder_yaw_rad": math.nan})


def test_a_world_drawn_for_another_ladder_is_refused(model: RobotModel) -> None:
    with pytest.raises(ParameterError, match="rungs"):
        scene_for(model, ServoModel(model.stall_torque_nm), 3, draw(3, 4))


def test_no_seed_builds_the_nominal_scene(model: RobotModel) -> None:
    nominal = _scene(model, None)
    zero = Perturbation(1, (0.0,) * 4, (0.0,) * 4, 0.0, 0.0, 1.0, (1.0,) * 18, (0.0,) * 18)
    assert to_mjcf(nominal) == to_mjcf(scene_for(model, nominal.servo, 1, zero))
    assert np.array_equal(nominal.initial_posture(), nominal.start_posture())
    assert np.array_equal(nominal.start_goal(), nominal.start_posture())


def test_the_perturbed_rungs_move_and_the_hooks_start_on_them(model: RobotModel) -> None:
    scene = _scene(model, 5)
    p = scene.perturbation
    assert p is not None
    points, along = scene.rung_lines()
    nominal, _ = _scene(model, None).rung_lines()
    moved = points - nominal
    # Heights and distances within 2 mm, plus the tilt over the ladder's length.
    tilt = math.tan(BOUNDS.ladder_rad) * (points[-1, 2] - points[0, 2])
    assert np.all(np.abs(moved[:, ::2]) <= BOUNDS.rung_m + tilt + 1e-12)
    assert np.any(np.abs(moved) > 1e-4)
    assert np.allclose(np.linalg.norm(along, axis=1), 1.0)
    assert math.isclose(math.asin(along[0, 0]), -p.ladder_yaw_rad, abs_tol=1e-12)
    # Each hook centre lies on the axis of the rung it starts on (world frame).
    lift = np.array([0.0, 0.0, scene.base_height_m])
    feet = kinematics(model).forward(scene.initial_posture()) + lift
    for leg, foot in enumerate(feet):
        k = scene.lower_rung + (1 if leg in UPPER_LEGS else 0)
        off = foot - points[k]
        gap = off - (off @ along[k]) * along[k]
        assert np.linalg.norm(gap) < 1e-9
    # The servos start commanded off that posture by the drawn offsets.
    assert np.allclose(scene.start_goal() - scene.initial_posture(), p.start_offset())


def test_the_backend_applies_mass_and_compliance(model: RobotModel) -> None:
    nominal, scene = SimBackend(_scene(model, None)), SimBackend(_scene(model, 9))
    p = scene.scene.perturbation
    assert p is not None
    mass = float(np.sum(scene.model.body_mass))
    assert mass == pytest.approx(float(np.sum(nominal.model.body_mass)) * p.mass_scale)
    kp = scene.model.actuator_gainprm[:, 0]
    assert np.allclose(kp, nominal.model.actuator_gainprm[:, 0] / np.array(p.compliance_scale))
    # No hook starts inside its rung.
    mujoco.mj_forward(scene.model, scene.data)
    depth = [scene.data.contact[c].dist for c in range(scene.data.ncon)]
    assert min(depth, default=0.0) > -1e-4


def test_the_realistic_servo_law_takes_each_servos_compliance(model: RobotModel) -> None:
    servo = ServoModel(model.stall_torque_nm, realistic=True)
    goal, seen = np.full(3, 0.1), np.zeros(3)
    stiff = np.array([0.9, 1.0, 1.1])
    tau = servo.torque(goal, seen, stiff)
    base = servo.torque(goal, seen)
    assert base[0] < servo.stall_torque_nm  # on the slope, not saturated
    assert tau[1] == base[1]
    assert tau[0] == pytest.approx(0.9 * base[0]) and tau[2] == pytest.approx(1.1 * base[0])


def _hold(model: RobotModel, seed: int | None, ticks: int = 60) -> np.ndarray:
    ctl = make_controller("proposed", model)
    scenario, runner = prepare("hold", ctl, 0.3, duration_s=ticks * 0.0176)
    run = simulate(model, runner, scenario, seed=seed, settle_s=0.2)
    return np.array([e.reading.q for e in run.log.events])


def test_the_same_seed_gives_the_same_bits_and_another_seed_differs(model: RobotModel) -> None:
    a, b = _hold(model, 4), _hold(model, 4)
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != _hold(model, 5).tobytes()
    assert a.tobytes() != _hold(model, None).tobytes()


def test_sim_and_record_take_a_seed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from asterisk_logs.cli import main  # noqa: PLC0415
    from asterisk_logs.log.load import open_log  # noqa: PLC0415

    assert main(["sim", "hold", "--duration", "0.3", "--seed", "7", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert Perturbation.from_dict(out["perturbation"]) == draw(7, 4)
    assert main(["sim", "hold", "--duration", "0.3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["perturbation"] is None
    log = tmp_path / "seeded.mcap"
    args = ["record", "--scenario", "hold", "--duration", "0.3", "--seed", "7", "--out", str(log)]
    assert main([*args, "--no-progress"]) == 0
    sim = open_log(log).metadata["sim"]
    assert sim["seed"] == "7"
    assert Perturbation.from_dict(json.loads(sim["perturbation"])) == draw(7, 4)
    capsys.readouterr()
    assert main(["sim", "hold", "--seed", "0"]) == 2
    assert "seed" in capsys.readouterr().err
    bad = ["record", "--backend", "dynamixel", "--port", "/dev/null", "--seed", "3", "--out"]
    assert main([*bad, str(tmp_path / "x.mcap")]) == 2
    assert "simulated world" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_a_start_off_the_hooked_posture_lifts_with_j1_held(model: RobotModel, seed: int) -> None:
    """The start posture 1 deg off per joint leaves leg 0's foot a few mm beside its J1 axis:
    following the foot's y (free 3-D IK), J1 turns towards 90 deg as the rung passes that
    joint's height, and the lift stalls (28 % at stall, 70 mm short); J1 held, it rises."""

    def lift(hold: str) -> dict[str, float]:
        ctl = make_controller("proposed", model, {"j1_hold": hold})
        scenario, runner = prepare("paper-lift", ctl, 0.3)
        return simulate(model, runner, scenario, seed=seed).summary

    held, free = lift("1"), lift("0")
    assert held["saturated_servo_max_fraction"] < 0.01
    assert held["rise_m"] == pytest.approx(0.3, abs=0.01)
    assert free["saturated_servo_max_fraction"] > 0.1
    assert free["rise_m"] < 0.26
