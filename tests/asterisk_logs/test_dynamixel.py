"""The Dynamixel backend through the real SDK against the bus emulator."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from dynamixel_sdk import port_handler

from asterisk_logs.analysis.lift import lift_postures
from asterisk_logs.backend import Backend
from asterisk_logs.dynamixel import table as dt
from asterisk_logs.dynamixel.backend import BusError, DynamixelBackend, DynamixelConfig
from asterisk_logs.dynamixel.emulator import BusEmulator, Faults
from asterisk_logs.errors import ParameterError
from asterisk_logs.geometry import RobotModel

pytestmark = pytest.mark.usefixtures("short_bus_timeouts")


def test_counts_and_angles() -> None:
    assert dt.to_counts(0.0) == 512 and dt.from_counts(512) == 0.0
    assert dt.from_counts(dt.to_counts(0.5, sign=-1, zero=500), sign=-1, zero=500) == (
        pytest.approx(0.5, abs=dt.RAD_PER_COUNT / 2)
    )
    assert dt.to_counts(10.0) == 1023 and dt.to_counts(-10.0) == 0


def test_connect_write_read(model: RobotModel) -> None:
    with BusEmulator() as bus:
        b = DynamixelBackend(DynamixelConfig(bus.path, max_step_rad=10.0), model)
        assert isinstance(b, Backend)
        table = bus.servos[4].table
        assert dt.get(table, "torque_enable") == 1 and dt.get(table, "return_delay_time") == 0
        assert dt.get(table, "cw_compliance_slope") == 32
        q0 = lift_postures(model, 2).q[0]
        for _ in range(30):  # the ideal servos move at ~9 rad/s
            b.write(q0)
            r = b.read()
            b.wait_period()
        assert r.all_fresh
        np.testing.assert_allclose(r.q, q0, atol=dt.RAD_PER_COUNT)
        b.close()
        assert dt.get(table, "torque_enable") == 0


def test_commands_are_clamped_to_limits_and_rate(model: RobotModel) -> None:
    with BusEmulator() as bus:
        b = DynamixelBackend(DynamixelConfig(bus.path, max_step_rad=0.01), model)
        b.write(np.zeros((6, 3)))
        b.write(np.full((6, 3), 0.5))  # 0.5 rad in one cycle: only 0.01 goes out
        np.testing.assert_allclose(b.last_sent, 0.01)
        wild = np.full((6, 3), 100.0)
        for _ in range(1000):
            b.write(wild)
        assert np.all(b.last_sent <= np.asarray(model.joint_max_rad) + 1e-12)
        b.close()


def test_missing_and_wrong_servos_are_named(model: RobotModel) -> None:
    with (
        BusEmulator(ids=range(1, 17)) as bus,
        pytest.raises(BusError, match=r"no reply from ids \[17, 18\]"),
    ):
        DynamixelBackend(DynamixelConfig(bus.path), model)
    with BusEmulator() as bus:
        dt.put(bus.servos[5].table, "model_number", 12)
        with pytest.raises(BusError, match=r"not DX-117: 5 \(model 12\)"):
            DynamixelBackend(DynamixelConfig(bus.path), model)
    with pytest.raises(BusError, match="cannot open"):
        DynamixelBackend(DynamixelConfig("/dev/no-such-port"), model)


def test_failed_and_possibly_stale_reads_are_not_fresh(model: RobotModel) -> None:
    with BusEmulator() as bus:
        b = DynamixelBackend(DynamixelConfig(bus.path), model)
        good = b.read()
        bus.faults = Faults(drop=1.0)
        r = b.read()
        assert not r.fresh.any() and np.array_equal(r.q, good.q)  # last good values kept
        assert np.all(b.failures == 1)
        bus.faults = Faults()
        r = b.read()
        assert not r.fresh.any()  # the read after a failure may be a late reply: stale
        for _ in range(3):  # a loaded machine may still lose a reply: not the point here
            r = b.read()
            if r.all_fresh:
                break
        assert r.all_fresh and np.all(b.failures == 0)
        bus.faults = Faults(error=1.0)
        b.read()
        assert np.all(b.error_bits & dt.ERR_OVERLOAD)
        b.close()


def test_config_file(tmp_path: Path) -> None:
    from asterisk_logs.dynamixel.backend import load_config  # noqa: PLC0415

    path = tmp_path / "bus.toml"
    signs = [1, -1, 1] * 6
    path.write_text(
        '[bus]\nport = "/dev/ttyUSB0"\nbaud = 57600\nreturn_delay = 10\n'
        f"[servos]\nsigns = {signs}\n"
        "[compliance]\nmargin = 0\nslope = 64\n[safety]\nmax_step_rad = 0.02\n"
    )
    c = load_config(path)
    assert (c.port, c.baud, c.return_delay, c.max_step_rad) == ("/dev/ttyUSB0", 57600, 10, 0.02)
    assert c.signs == tuple(signs) and c.compliance.slope == 64 and c.ids[0] == 1
    assert load_config(path, port="/dev/pts/3").port == "/dev/pts/3"
    path.write_text("[servos]\nids = [1, 2]\n[bus]\nport = 'x'\n")
    with pytest.raises(BusError, match="ids has 2 values"):
        load_config(path)
    path.write_text("[servos]\n")
    with pytest.raises(BusError, match="port is missing"):
        load_config(path)


def test_load_voltage_temperature_in_turn(model: RobotModel) -> None:
    with BusEmulator() as bus:
        for k, s in enumerate(bus.servos.values()):
            dt.put(s.table, "present_load", 0x400 | 512 if k == 1 else 256)
        b = DynamixelBackend(DynamixelConfig(bus.path), model)
        r = b.read()
        assert np.isnan(r.effort.reshape(-1)[1:]).all()  # one servo per cycle
        for _ in range(17):
            r = b.read()
        e = r.effort.reshape(-1)
        assert e[0] == pytest.approx(256 / 1023 * model.stall_torque_nm)
        assert e[1] == pytest.approx(-512 / 1023 * model.stall_torque_nm)
        assert b.voltage_v[3] == 12.0 and b.temperature_c[3] == 35
        b.close()


@pytest.mark.parametrize("kind", ["drop", "corrupt", "wrong_id", "late"])
def test_every_fault_kind_gives_stale_readings_never_wrong_ones(
    model: RobotModel, kind: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Under each fault, a reading marked fresh is the servo's true position; faults are counted."""
    if kind == "late":  # the SDK's real timeout, so a 40 ms late reply lands on the next request
        monkeypatch.setattr(port_handler, "LATENCY_TIMER", 16)
    with BusEmulator() as bus:
        b = DynamixelBackend(DynamixelConfig(bus.path, max_step_rad=10.0), model)
        q0 = lift_postures(model, 2).q[0]
        for _ in range(20):  # settle the ideal servos at q0
            b.write(q0)
            b.read()
            b.wait_period()
        bus.faults = Faults(**{kind: 0.3}, seed=3)
        q1 = q0 + 0.2  # move: a stale value would now differ from the truth
        stale = 0
        for _ in range(3):  # the ideal servos reach q1 within about a cycle
            b.write(q1)
            b.read()
            b.wait_period()
        for _ in range(12):
            b.write(q1)
            r = b.read()
            b.wait_period()
            truth = np.array(
                [
                    dt.from_counts(dt.get(bus.servos[i].table, "present_position"))
                    for i in b.config.ids
                ]
            ).reshape(6, 3)
            stale += int((~r.fresh).sum())
            # A fresh value is the position (to a count); an old reply taken as new would be q0's.
            assert np.all(np.abs(r.q[r.fresh] - truth[r.fresh]) <= dt.RAD_PER_COUNT)
        assert stale > 0
        counted = b.timeouts.sum() + b.corrupt.sum()
        assert counted > 0
        b.close()


@pytest.mark.parametrize("baud", [1_000_000, 57_600, 2_000_000, 9_600, 123_456])
def test_baud_rates_a_dx117_can_set(baud: int) -> None:
    value = dt.baud_register(baud)
    assert abs(2_000_000 / (value + 1) - baud) <= dt.BAUD_TOLERANCE * baud


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"baud": -1}, "baud rate -1"),
        ({"baud": 5}, "not one a DX-117 can set"),
        ({"baud": 3_000_000}, "not one a DX-117 can set"),
        ({"return_delay": -4}, "return delay -4"),
        ({"return_delay": 255}, "return delay 255"),
    ],
)
def test_config_and_emulator_refuse_bus_settings_a_dx117_lacks(
    kwargs: dict[str, int], message: str
) -> None:
    with pytest.raises(ParameterError, match=message):
        DynamixelConfig("/dev/null", **kwargs)
    with pytest.raises(ParameterError, match=message):
        BusEmulator(**kwargs)
