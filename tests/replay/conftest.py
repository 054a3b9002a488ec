"""A short recorded lift for the replay tests (the recorder tests' fixture, reused)."""

from __future__ import annotations

from pathlib import Path

import pytest

from asterisk_logs.controllers import make_controller
from asterisk_logs.geometry import default_model
from asterisk_logs.scenarios import Scenario, paper_lift
from recorder.record import RecordResult
from recorder.simulated import record_sim


@pytest.fixture(scope="session")
def lift_log(tmp_path_factory: pytest.TempPathFactory) -> RecordResult:
    full = paper_lift(0.3)
    scenario = Scenario("paper-lift", (0.0,) * 20 + full.d_move[200:260], 20, 80)
    model = default_model()
    out: Path = tmp_path_factory.mktemp("replay") / "lift.mcap"
    return record_sim(model, make_controller("proposed", model), "proposed", scenario, out)
