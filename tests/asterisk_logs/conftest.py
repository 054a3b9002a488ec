"""A tiny real log for the CLI tests of the verbs that read one."""

from __future__ import annotations

import pytest

from recorder.record import RecordResult


@pytest.fixture(scope="session")
def tiny_log(tmp_path_factory: pytest.TempPathFactory) -> RecordResult:
    """Ten ticks holding still, recorded in the simulator."""
    from asterisk_logs.controllers import make_controller  # noqa: PLC0415
    from asterisk_logs.geometry import default_model  # noqa: PLC0415
    from asterisk_logs.scenarios import Scenario  # noqa: PLC0415
    from recorder.simulated import record_sim  # noqa: PLC0415

    model = default_model()
    out = tmp_path_factory.mktemp("cli") / "hold.mcap"
    scenario = Scenario("hold", (0.0,) * 10, 10, 10)
    return record_sim(model, make_controller("proposed", model), "proposed", scenario, out)
