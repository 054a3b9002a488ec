"""Recording through the Dynamixel backend on the bus emulator: the same log as in simulation
plus /bus/stats; replay and view work on it; a dying servo ends in a safe stop."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

from asterisk_logs.cli import main
from asterisk_logs.controllers import make_controller
from asterisk_logs.dynamixel import table as dt
from asterisk_logs.dynamixel.backend import DynamixelConfig
from asterisk_logs.dynamixel.emulator import BusEmulator
from asterisk_logs.geometry import RobotModel
from asterisk_logs.log import schema
from asterisk_logs.log.load import open_log
from asterisk_logs.scenarios import hold
from recorder.hardware import record_dynamixel

pytestmark = pytest.mark.usefixtures("short_bus_timeouts")


def test_record_on_the_bus_gives_the_simulation_schema_plus_bus_stats(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "hw.mcap"
    with BusEmulator() as bus:
        argv = ["record", "--backend", "dynamixel", "--port", bus.path, "--scenario", "hold"]
        assert main([*argv, "--duration", "0.5", "--out", str(out)]) == 0
    log = open_log(out, strict=True)
    assert set(log.topics) == set(schema.HARDWARE_TOPICS)
    assert log.metadata["run"]["backend"] == "dynamixel"
    stats = log.frame("/bus/stats")
    assert len(stats) == len(log.frame("/controller/state")) == 28
    assert (stats.filter(like="timeouts/") == 0).all().all()
    assert stats["latency_us/leg0/j1"].min() > 0
    capsys.readouterr()
    assert main(["replay", str(out), "--json"]) == 0
    assert '"identical": true' in capsys.readouterr().out
    assert main(["view", str(out), "--save", str(tmp_path / "hw.rrd")]) == 0


def test_a_servo_dying_mid_run_ends_in_a_safe_stop(model: RobotModel, tmp_path: Path) -> None:
    out = tmp_path / "dying.mcap"
    with BusEmulator() as bus:
        timer = threading.Timer(0.3, lambda: bus.servos.pop(7))  # servo 7 goes silent
        timer.start()
        result = record_dynamixel(
            model,
            make_controller("proposed", model),
            "proposed",
            hold(5.0),
            DynamixelConfig(bus.path),
            out,
            hold_s=0.1,
        )
        timer.join()
        remaining = bus.servos[8].table
        assert dt.get(remaining, "torque_enable") == 0  # torque off after the hold
    assert result.outcome.stop_reason == "safe stop: servo 7 did not answer 5 times"
    log = open_log(out, strict=True)  # finished cleanly
    events = list(log.frame("/events")["msg"])
    assert events[-1] == "end: safe stop: servo 7 did not answer 5 times"
    state = log.frame("/controller/state")
    assert len(state) >= 3 and list(state["tick"]) == list(range(len(state)))
    # The ticks after the servo went silent were held (no controller step) but still logged.
    joints = log.frame("/joint_states")
    assert len(joints) >= len(state) + 5


def test_bad_port_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["record", "--backend", "dynamixel", "--port", "/dev/nonexistent", "--out"]
    assert main([*argv, str(tmp_path / "x.mcap")]) == 2
    assert "cannot open /dev/nonexistent" in capsys.readouterr().err
    assert main(["record", "--backend", "dynamixel", "--out", str(tmp_path / "y.mcap")]) == 2


def test_software_in_the_loop_paper_lift(model: RobotModel, tmp_path: Path) -> None:
    """The Dynamixel backend drives the simulated robot through the wire protocol (real time,
    about 11 s); the log replays like a simulation log."""
    from asterisk_logs.scenarios import make_scenario  # noqa: PLC0415
    from replay.replay import replay  # noqa: PLC0415
    from sim.sil import SilModel  # noqa: PLC0415

    sil = SilModel(model)
    out = tmp_path / "sil.mcap"
    ctl = make_controller("proposed", model)
    with BusEmulator(model=sil) as bus:
        result = record_dynamixel(
            model,
            ctl,
            "proposed",
            make_scenario("paper-lift", ctl, 0.3),
            DynamixelConfig(bus.path),
            out,
        )
    assert result.outcome.stop_reason is None and result.outcome.ticks == 600
    rise = sil.backend.truth().body_pos[2] - sil.z0
    assert rise == pytest.approx(0.3, abs=0.03)
    stats = open_log(out).frame("/bus/stats")
    # How many cycles overrun 17.6 ms depends on the machine's load (in one process the SDK,
    # the emulator and the physics share the GIL: 30-90 of 600 on these shared VMs), so it is
    # a benchmark's figure (benchmarks/bus.py), not asserted here; the counter is recorded, and
    # the lift completes anyway (checked above).
    overruns = stats["overruns"].to_numpy()
    assert len(overruns) > 0 and (np.diff(overruns.astype(np.int64)) >= 0).all()
    assert overruns[-1] <= result.outcome.ticks
    assert replay(out).report["identical"] is True


def test_the_climbing_gait_runs_on_the_bus(tmp_path: Path) -> None:
    """``--scenario climb`` on the Dynamixel backend: the gait drives the servos through the
    wire protocol and its phase, roles and events are in the log (ideal emulated servos; the
    climb itself is proven in simulation)."""
    out = tmp_path / "climb.mcap"
    with BusEmulator() as bus:
        argv = ["record", "--backend", "dynamixel", "--port", bus.path, "--scenario", "climb"]
        assert main([*argv, "--rungs", "1", "--duration", "0.5", "--out", str(out)]) == 0
    log = open_log(out, strict=True)
    assert log.metadata["run"]["scenario"] == "climb" and "gait" in log.metadata
    state = log.frame("/controller/state")
    # 0.5 s of 17.6 ms periods: 28 ticks, fewer when a loaded machine overruns some periods.
    assert 0 < len(state) <= 28 and set(state["phase"]) == {"lift"}
    assert state["tick"].tolist() == list(range(len(state)))
    assert (state[[f"role/leg{i}" for i in range(6)]] == 0).all().all()  # all legs hold
