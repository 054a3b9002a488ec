"""Shared fixtures: the packaged geometry (as a model and as TOML text) and its kinematics."""

from __future__ import annotations

from importlib import resources

import pytest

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
