"""The first hour on the robot, on the emulator: ``bus scan`` finds what answers and names the
missing ids, ``bus calibrate`` finds the servos' hidden zeros and signs by a person's moves,
``bus check`` reads the joints back through them, ``record --torque-off`` logs a limp robot."""

from __future__ import annotations

import json
import math
import random
import re
from pathlib import Path

import numpy as np
import pytest

from asterisk_logs.cli import main
from asterisk_logs.dynamixel import table as dt
from asterisk_logs.dynamixel.backend import load_config
from asterisk_logs.dynamixel.emulator import BusEmulator
from asterisk_logs.dynamixel.setup import MIN_MOVE_COUNTS, positive_move
from asterisk_logs.log.load import open_log

pytestmark = pytest.mark.usefixtures("short_bus_timeouts")

IDS = tuple(range(1, 19))


def hidden_mounting(seed: int = 4) -> tuple[dict[int, int], dict[int, int]]:
    """Zeros and signs as servos come mounted: anywhere near the centre, either way round."""
    rng = random.Random(seed)
    return (
        {i: rng.randint(300, 720) for i in IDS},
        {i: rng.choice((-1, 1)) for i in IDS},
    )


class Person:
    """Does what ``bus calibrate`` asks, on the emulated robot."""

    def __init__(self, bus: BusEmulator, nudge_rad: float = 0.1) -> None:
        self.bus = bus
        self.nudge = nudge_rad
        self.asked: list[str] = []

    def __call__(self, text: str) -> None:
        self.asked.append(text)
        if "reference posture:" in text:
            for sid in IDS:
                self.bus.move_by_hand(sid, 0.0)
        elif m := re.match(r"servo (\d+): back to the reference", text):
            self.bus.move_by_hand(int(m.group(1)), 0.0)
        elif m := re.match(r"servo (\d+): ", text):
            self.bus.move_by_hand(int(m.group(1)), self.nudge)


def test_scan_lists_every_servo_and_the_missing_ids(capsys: pytest.CaptureFixture[str]) -> None:
    with BusEmulator(ids=(*range(1, 5), *range(6, 18), 30)) as bus:
        code = main(["bus", "scan", "--port", bus.path, "--max-id", "40", "--json"])
    assert code == 3  # expected servos are missing
    report = json.loads(capsys.readouterr().out)
    assert [s["id"] for s in report["found"]] == [*range(1, 5), *range(6, 18), 30]
    assert report["missing"] == [5, 18] and report["unexpected"] == [30]
    first = report["found"][0]
    assert first["model"] == 117 and first["firmware"] == 24
    assert first["voltage_v"] == 12.0 and first["temperature_c"] == 35 and first["errors"] == []


def test_scan_of_a_complete_bus_exits_0(capsys: pytest.CaptureFixture[str]) -> None:
    with BusEmulator() as bus:
        assert main(["bus", "scan", "--port", bus.path, "--max-id", "20"]) == 0
    out = capsys.readouterr().out
    assert "18 servo(s)" in out and "missing of the 18 expected ids: none" in out


def test_calibrate_finds_the_hidden_zeros_and_signs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    zeros, signs = hidden_mounting()
    out = tmp_path / "bus.toml"
    with BusEmulator(zeros=zeros, signs=signs) as bus:
        for sid in IDS:  # torque on, somewhere else: calibrate must take it off
            dt.put(bus.servos[sid].table, "torque_enable", 1)
            bus.move_by_hand(sid, 0.3)
        person = Person(bus)
        monkeypatch.setattr("builtins.input", person)
        assert main(["bus", "calibrate", "--port", bus.path, "--out", str(out)]) == 0
        assert all(dt.get(bus.servos[i].table, "torque_enable") == 0 for i in IDS)
    config = load_config(out)
    assert config.zeros == tuple(zeros[i] for i in IDS)
    assert config.signs == tuple(signs[i] for i in IDS)
    assert config.port == bus.path and config.ids == IDS
    assert "the 880 mm span posture" in person.asked[0]
    assert positive_move(0, 0) in person.asked[1]  # servo 1 is leg 0 J1
    assert "bus check --bus-config" in capsys.readouterr().out


def test_calibrate_refuses_a_joint_that_did_not_move(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    with BusEmulator() as bus:
        person = Person(bus, nudge_rad=(MIN_MOVE_COUNTS - 2) * dt.RAD_PER_COUNT)
        monkeypatch.setattr("builtins.input", person)
        assert main(["bus", "calibrate", "--port", bus.path, "--out", str(tmp_path / "b.toml")])
    err = capsys.readouterr().err
    assert err.startswith("error: servo 1 (leg 0 J1) moved 8 counts") and "3 deg" in err
    assert not (tmp_path / "b.toml").exists()


def test_check_reads_each_joint_through_the_calibration(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    zeros, signs = hidden_mounting(7)
    out = tmp_path / "bus.toml"
    posture = np.radians(np.arange(18) * 5.0 - 40.0)  # -40..45 deg, one per joint
    with BusEmulator(zeros=zeros, signs=signs) as bus:
        person = Person(bus)
        monkeypatch.setattr("builtins.input", person)
        assert main(["bus", "calibrate", "--port", bus.path, "--out", str(out)]) == 0
        capsys.readouterr()
        for sid, angle in zip(IDS, posture.tolist(), strict=True):
            bus.move_by_hand(sid, angle)
        assert main(["bus", "check", "--bus-config", str(out), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    got = np.array([r["angle_deg"] for r in rows])
    assert got == pytest.approx(np.degrees(posture), abs=math.degrees(dt.RAD_PER_COUNT))
    assert [r["off_deg"] for r in rows] == pytest.approx(got)  # the reference is all zeros
    assert all(r["in_range"] for r in rows) and rows[4]["joint"] == "J2" and rows[4]["leg"] == 1


def test_record_torque_off_logs_a_limp_robot(tmp_path: Path) -> None:
    zeros, signs = hidden_mounting(9)
    cfg = tmp_path / "bus.toml"
    posture = np.radians(np.linspace(-30.0, 30.0, 18))
    with BusEmulator(zeros=zeros, signs=signs) as bus:
        cfg.write_text(
            f'[bus]\nport = "{bus.path}"\n[servos]\n'
            f"signs = {[signs[i] for i in IDS]}\nzeros = {[zeros[i] for i in IDS]}\n"
            "[safety]\ntorque_off_on_close = false\n"  # torque stays as the run left it
        )
        for sid, angle in zip(IDS, posture.tolist(), strict=True):
            bus.move_by_hand(sid, angle)
        goals = [dt.get(bus.servos[i].table, "goal_position") for i in IDS]
        out = tmp_path / "limp.mcap"
        argv = ["record", "--backend", "dynamixel", "--bus-config", str(cfg), "--torque-off"]
        argv += ["--scenario", "hold", "--duration", "0.3", "--out", str(out), "--no-progress"]
        assert main(argv) == 0
        assert all(dt.get(bus.servos[i].table, "torque_enable") == 0 for i in IDS)
        assert [dt.get(bus.servos[i].table, "goal_position") for i in IDS] == goals  # none sent
    joints = open_log(out, strict=True).frame("/joint_states")
    measured = joints.filter(like="position/").to_numpy()
    assert len(joints) >= 5
    assert measured[-1] == pytest.approx(posture, abs=dt.RAD_PER_COUNT)


def test_torque_off_is_for_the_robot_only(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["record", "--torque-off", "--scenario", "hold", "--out", str(tmp_path / "x.mcap")]
    assert main(argv) == 2
    assert "--torque-off with --backend sim" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["bus", "scan"], "bus scan needs --port"),
        (["bus", "calibrate", "--port", "p"], "give --out FILE.toml"),
        (["bus", "calibrate", "--port", "p", "--out", "b.json"], "not a .toml file"),
        (["bus", "check", "--port", "p"], "give --bus-config bus.toml"),
        (["bus", "scan", "--port", "p", "--out", "b.toml"], "only bus calibrate writes"),
        (["bus", "scan", "--port", "p", "--max-id", "300"], "--max-id 300"),
        (["bus", "scan", "--port", "/dev/nonexistent-port"], "cannot open /dev/nonexistent"),
        (["bus", "scan", "--port", "p", "--baud", "5"], "baud rate 5 bps"),
    ],
)
def test_bus_bad_arguments_exit_2(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err
