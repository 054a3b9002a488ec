"""A declared channel is registered, written every tick and read back through its definition."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from asterisk_logs.errors import ParameterError
from asterisk_logs.log.channels import TickChannel, float64_channel
from asterisk_logs.log.load import open_log
from asterisk_logs.run import RunSpec
from recorder.backends import record


def test_a_declared_channel_holds_its_values(tmp_path: Path) -> None:
    channel = float64_channel(
        "/controller/e_zsum", lambda t: None if t.state is None else t.state.e_zsum
    )
    path = record(RunSpec(scenario="hold", duration_s=0.2), tmp_path / "c.mcap", channels=[channel])
    log = open_log(path.path, strict=True)
    got = log.frame("/controller/e_zsum")
    state = log.frame("/controller/state")
    np.testing.assert_array_equal(got.index, state.index)
    np.testing.assert_array_equal(got["data"].to_numpy(), state["e_zsum"].to_numpy())


def test_a_channel_of_the_format_cannot_be_declared_again() -> None:
    with pytest.raises(ParameterError, match="'/tf'"):
        TickChannel("/tf", "std_msgs/msg/Float64", "float64 data\n", lambda t: None)
