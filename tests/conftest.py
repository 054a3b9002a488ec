"""Shared fixtures: the packaged geometry (as a model and as TOML text) and its kinematics;
short SDK timeouts for the tests that talk to the bus emulator."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from importlib import resources

import pytest
from dynamixel_sdk import port_handler

from asterisk_logs.geometry import RobotModel, default_model
from asterisk_logs.kinematics import Kinematics, kinematics


@pytest.fixture(scope="session")
def model() -> RobotModel:
    return default_model()


@pytest.fixture(scope="session")
def kin(model: RobotModel) -> Kinematics:
    return kinematics(model)


@pytest.fixture(scope="session")
def packaged_toml() -> str:
    """Text of the packaged geometry file, to write modified copies from."""
    return resources.files("asterisk_logs").joinpath("data/asterisk.toml").read_text("utf-8")


@pytest.fixture
def short_bus_timeouts(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """The SDK waits 2 x LATENCY_TIMER + 2 ms for a reply; 16 is for USB adapters: 6 gives a
    14 ms timeout, ample for a pty on a loaded machine and still short of a 40 ms late reply."""
    monkeypatch.setattr(port_handler, "LATENCY_TIMER", 6)
    # The SDK busy-polls holding the GIL; the in-process emulator thread must get it quickly.
    interval = sys.getswitchinterval()
    sys.setswitchinterval(0.0002)
    yield
    sys.setswitchinterval(interval)
