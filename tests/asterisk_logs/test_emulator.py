"""The bus emulator against the real dynamixel-sdk: every instruction, every fault kind."""

from __future__ import annotations

import os
import time
from collections.abc import Iterator

import dynamixel_sdk as sdk
import pytest
from dynamixel_sdk import port_handler

from asterisk_logs.dynamixel import table as dt
from asterisk_logs.dynamixel.emulator import BusEmulator, Faults, checksum, parse_faults

pytestmark = pytest.mark.usefixtures("short_bus_timeouts")


def _open(bus: BusEmulator) -> tuple[sdk.PortHandler, sdk.Protocol1PacketHandler]:
    port = sdk.PortHandler(bus.path)
    assert port.openPort() and port.setBaudRate(1_000_000)
    return port, sdk.PacketHandler(1.0)


@pytest.fixture
def bus() -> Iterator[BusEmulator]:
    with BusEmulator(return_delay=0) as b:
        yield b


def test_ping_read_write(bus: BusEmulator) -> None:
    port, pk = _open(bus)
    assert pk.ping(port, 7) == (dt.DX117_MODEL, sdk.COMM_SUCCESS, 0)
    assert pk.ping(port, 40)[1] == sdk.COMM_RX_TIMEOUT  # nobody has id 40
    assert pk.read2ByteTxRx(port, 3, dt.REG["model_number"][0]) == (117, sdk.COMM_SUCCESS, 0)
    assert pk.write1ByteTxRx(port, 3, dt.REG["torque_enable"][0], 1) == (sdk.COMM_SUCCESS, 0)
    assert pk.write2ByteTxRx(port, 3, dt.REG["goal_position"][0], 600) == (sdk.COMM_SUCCESS, 0)
    time.sleep(0.15)  # ideal servo: 88 counts at ~1740 counts/s
    assert pk.read2ByteTxRx(port, 3, dt.REG["present_position"][0])[0] == 600
    assert pk.read2ByteTxRx(port, 4, dt.REG["present_position"][0])[0] == dt.CENTRE  # torque off
    port.closePort()


def test_sync_write_reg_write_action_reset(bus: BusEmulator) -> None:
    port, pk = _open(bus)
    goal = dt.REG["goal_position"][0]
    sync = sdk.GroupSyncWrite(port, pk, goal, 2)
    for sid in range(1, 19):
        sync.addParam(sid, (500 + sid).to_bytes(2, "little"))
    assert sync.txPacket() == sdk.COMM_SUCCESS
    assert [pk.read2ByteTxRx(port, s, goal)[0] for s in (1, 9, 18)] == [501, 509, 518]
    assert pk.regWriteTxRx(port, 5, goal, 2, (100).to_bytes(2, "little"))[0] == sdk.COMM_SUCCESS
    assert pk.read2ByteTxRx(port, 5, goal)[0] == 505  # not yet
    assert pk.read1ByteTxRx(port, 5, dt.REG["registered"][0])[0] == 1
    assert pk.action(port, 5) == sdk.COMM_SUCCESS
    assert pk.read2ByteTxRx(port, 5, goal)[0] == 100
    pk.write1ByteTxRx(port, 6, dt.REG["return_delay_time"][0], 9)
    assert pk.factoryReset(port, 6)[0] == sdk.COMM_SUCCESS
    assert pk.read1ByteTxRx(port, 6, dt.REG["return_delay_time"][0])[0] == 250  # factory value
    assert pk.write1ByteTxRx(port, sdk.BROADCAST_ID, dt.REG["led"][0], 1)[0] == sdk.COMM_SUCCESS
    assert pk.read1ByteTxRx(port, 12, dt.REG["led"][0])[0] == 1
    data, res, err = pk.readTxRx(port, 3, 60, 2)  # beyond the table: error, no data
    assert res == sdk.COMM_SUCCESS and err & dt.ERR_RANGE and len(data) < 2
    with pytest.raises(IndexError):  # the SDK's read2ByteTxRx cannot take that
        pk.read2ByteTxRx(port, 3, 60)
    port.closePort()


def test_a_request_with_a_bad_checksum_gets_the_checksum_error(bus: BusEmulator) -> None:
    fd = os.open(bus.path, os.O_RDWR | os.O_NOCTTY)
    try:
        body = bytes([3, 2, 0x01])  # PING id 3
        os.write(fd, b"\xff\xff" + body + bytes([checksum(body) ^ 1]))
        time.sleep(0.05)
        reply = os.read(fd, 64)
        assert reply[:3] == b"\xff\xff\x03" and reply[4] & dt.ERR_CHECKSUM
    finally:
        os.close(fd)


def test_wire_time_follows_baud_and_return_delay() -> None:
    with BusEmulator(baud=57_600) as bus:  # factory return delay: 500 µs
        port, pk = _open(bus)
        expected = bus.wire_time(8, 3)  # a 2-byte read's status packet
        assert expected == pytest.approx(500e-6 + 8 * 10 / (2_000_000 / 35))
        t0 = time.perf_counter()
        for _ in range(20):
            pk.read2ByteTxRx(port, 3, dt.REG["present_position"][0])
        assert (time.perf_counter() - t0) / 20 >= expected
        port.closePort()


@pytest.mark.parametrize(
    ("kind", "result", "error"),
    [
        ("drop", sdk.COMM_RX_TIMEOUT, 0),
        ("corrupt", sdk.COMM_RX_CORRUPT, 0),
        ("wrong_id", sdk.COMM_RX_TIMEOUT, 0),
        ("error", sdk.COMM_SUCCESS, dt.ERR_OVERLOAD),
    ],
)
def test_fault_kinds_as_the_sdk_sees_them(kind: str, result: int, error: int) -> None:
    with BusEmulator(return_delay=0, faults=Faults(**{kind: 1.0})) as bus:
        port, pk = _open(bus)
        _, got, err = pk.read2ByteTxRx(port, 3, dt.REG["present_position"][0])
        assert got == result and err & error == error
        port.closePort()


def test_a_late_reply_becomes_the_answer_to_the_next_request(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The SDK hazard the backend guards against: a late reply answers the next request. With
    the SDK's real timeout (about 34 ms) a reply 40 ms late lands inside the wait for the next
    request."""
    monkeypatch.setattr(port_handler, "LATENCY_TIMER", 16)
    with BusEmulator(return_delay=0, faults=Faults(late=1.0)) as bus:
        port, pk = _open(bus)
        goal = dt.REG["goal_position"][0]
        assert pk.read2ByteTxRx(port, 3, goal)[1] == sdk.COMM_RX_TIMEOUT  # gave up at ~34 ms
        bus.faults.late = 0.0
        # The late status (goal 512) arrives at 40 ms, after the SDK sent its next requests:
        pk.write2ByteTxRx(port, sdk.BROADCAST_ID, goal, 700)  # no status for a broadcast
        assert pk.read2ByteTxRx(port, 3, goal)[:2] == (512, sdk.COMM_SUCCESS)  # stale!
        time.sleep(0.02)
        # The SDK clears its input before each request, so the following read is right again.
        assert pk.read2ByteTxRx(port, 3, goal)[:2] == (700, sdk.COMM_SUCCESS)
        port.closePort()


def test_fault_specs_parse_and_are_checked() -> None:
    f = parse_faults("drop=0.01,corrupt=0.005,late=0.002")
    assert (f.drop, f.corrupt, f.late) == (0.01, 0.005, 0.002)
    from asterisk_logs.errors import ParameterError  # noqa: PLC0415

    with pytest.raises(ParameterError, match="NAME=P"):
        parse_faults("explode=1")
    with pytest.raises(ParameterError, match="probability"):
        parse_faults("drop=2")
