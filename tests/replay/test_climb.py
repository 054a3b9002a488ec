"""Logs of climbs: the gait's phase, roles and events are recorded; free replay reproduces
them bit for bit; forced replay is refused with a clear message; resim climbs again; the views
show the phase and the swing paths."""

from __future__ import annotations

from pathlib import Path

import pytest
import rerun as rr

from asterisk_logs.cli import main
from asterisk_logs.controllers import make_controller
from asterisk_logs.gait.climb import PHASES, ROLES
from asterisk_logs.geometry import RobotModel
from asterisk_logs.log.load import open_log
from asterisk_logs.log.model import recorded_model
from asterisk_logs.log.scan import LogFormatError
from asterisk_logs.scenarios import prepare
from recorder.record import RecordResult
from recorder.simulated import record_sim
from replay.replay import ReplayError, load_inputs, replay
from replay.resim import resimulate


@pytest.fixture(scope="module")
def climb_log(model: RobotModel, tmp_path_factory: pytest.TempPathFactory) -> RecordResult:
    out = tmp_path_factory.mktemp("climb") / "climb.mcap"
    scenario, runner = prepare("climb", make_controller("proposed", model), 0.3, rungs=2)
    return record_sim(model, runner, "proposed", scenario, out)


def test_a_climb_on_another_ladder_replays_on_that_ladder(
    model: RobotModel, tmp_path: Path
) -> None:
    """The geometry file is attached, the run's ladder (``--l``) is in the robot_geometry
    record: replay and the views use it, so a 250 mm lift replays bit for bit (the lift's
    schedule and eq. (8)'s rung forces depend on the spacing). A damaged value is named."""
    m = model.with_ladder(rung_spacing_m=0.25)
    scenario, runner = prepare("climb", make_controller("proposed", m), 0.25, rungs=1)
    path = record_sim(m, runner, "proposed", scenario, tmp_path / "l250.mcap").path
    log = open_log(path)
    assert recorded_model(log).ladder.rung_spacing_m == 0.25
    assert load_inputs(path).model == m
    result = replay(path)
    assert result.report["identical"] and result.report["phases_and_roles_identical"]
    log.metadata["robot_geometry"]["ladder.rung_spacing_m"] = "-1"
    with pytest.raises(LogFormatError, match=r"ladder.rung_spacing_m = '-1'"):
        recorded_model(log)


def test_the_log_has_the_gait_phase_roles_and_events(climb_log: RecordResult) -> None:
    log = open_log(climb_log.path, strict=True)
    assert log.metadata["run"]["scenario"] == "climb" and log.metadata["run"]["rungs"] == "2"
    assert "gait" in log.metadata
    state = log.frame("/controller/state")
    assert list(state["phase"].cat.categories) == list(PHASES)
    assert set(state["phase"]) == {"hold", "left", "mid", "right", "lift"}
    roles = state[[f"role/leg{i}" for i in range(6)]]
    assert set(roles.stack().unique()) == set(range(len(ROLES)))  # every role was used
    events = log.frame("/events")["msg"].tolist()
    assert any("leg 4 seated on rung +0" in m for m in events)
    assert any("body lifted, 2 rung(s) climbed" in m for m in events)
    # The recorder's summary has the climb criterion too: the hooks at the lift after the moves.
    summary = climb_log.summary
    phase = state["phase"].astype(str).tolist()
    starts = [t for t in range(1, len(phase)) if phase[t] == "lift" and phase[t - 1] != "lift"]
    assert [c["tick"] for c in summary["hook_checks"]] == starts and len(starts) == 1
    check = summary["hook_checks"][0]
    assert check["expected"] == check["touching"] == [3, 3, 2, 2, 2, 3] and all(check["in_u"])
    assert summary["hooks_seated_right"] is True


def test_free_replay_reproduces_the_climb_bit_for_bit(climb_log: RecordResult) -> None:
    result = replay(climb_log.path)
    assert result.report["identical"] and result.report["phases_and_roles_identical"]


def test_forced_replay_of_a_climb_is_refused_clearly(
    climb_log: RecordResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(ReplayError, match="free or --mode resim"):
        replay(climb_log.path, mode="forced")
    argv = ["replay", str(climb_log.path), "--mode", "forced", "--out", str(tmp_path / "f.mcap")]
    assert main(argv) == 2
    assert "is a climb" in capsys.readouterr().err


def test_resim_climbs_again_with_a_changed_controller(
    climb_log: RecordResult, tmp_path: Path
) -> None:
    from replay.replay import build_controller  # noqa: PLC0415

    inputs = load_inputs(climb_log.path)
    ctl = build_controller(inputs, "previous", {})
    out = resimulate(inputs, ctl, "previous", tmp_path / "resim.mcap")
    assert out.outcome.stop_reason is None
    assert out.summary["rise_m"] == pytest.approx(0.6, abs=0.02)


def test_the_views_show_phase_roles_and_swing_paths(
    climb_log: RecordResult, tmp_path: Path
) -> None:
    rrd = tmp_path / "climb.rrd"
    assert main(["view", str(climb_log.path), "--save", str(rrd)]) == 0
    scalars: dict[str, list[float]] = {}
    entities = set()
    for chunk in rr.chunk.RrdReader(str(rrd)).stream():
        entities.add(chunk.entity_path)
        batch = chunk.to_record_batch()
        if "Scalars:scalars" in batch.schema.names:
            values = batch.column("Scalars:scalars").to_pylist()
            scalars.setdefault(chunk.entity_path, []).extend(v[0] for v in values)
    phase = scalars["/gait/climb/phase"]
    assert sorted(set(phase)) == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert max(scalars["/gait/climb/role/leg3"]) == len(ROLES) - 1  # approach
    assert {f"/world/climb/swings/leg{i}" for i in range(6)} <= entities
