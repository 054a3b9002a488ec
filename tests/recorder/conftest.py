"""A short recorded log shared by the recorder tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from asterisk_logs.controllers import make_controller
from asterisk_logs.geometry import default_model
from asterisk_logs.scenarios import Scenario, paper_lift
from recorder.record import RecordResult
from recorder.simulated import record_sim


def short_lift() -> Scenario:
    """20 still ticks, 30 lifting, 10 settling: every phase in about a second."""
    full = paper_lift(0.3)
    d_move = (0.0,) * 20 + full.d_move[200:230] + (0.0,) * 10
    return Scenario("paper-lift", d_move, lift_start=20, lift_end=50)


@pytest.fixture(scope="session")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> RecordResult:
    model = default_model()
    ctl = make_controller("proposed", model)
    out: Path = tmp_path_factory.mktemp("logs") / "run.mcap"
    return record_sim(model, ctl, "proposed", short_lift(), out)
