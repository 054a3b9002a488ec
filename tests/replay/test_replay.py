"""Replay: bit-identical free replay, divergence reports, forced vs free, resim, bad input."""

from __future__ import annotations

import dataclasses
import json
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from asterisk_logs.cli import main
from asterisk_logs.controllers import PreviousParams, ProposedParams, make_controller
from asterisk_logs.controllers.state import STATE_SLICES
from asterisk_logs.gait.climb import ClimbGait
from asterisk_logs.geometry import default_model
from asterisk_logs.log import schema
from asterisk_logs.log.load import open_log
from asterisk_logs.log.writer import LogWriter
from recorder.record import RecordResult
from replay.replay import ReplayError, build_controller, climb_gait, load_inputs, replay

F_M = STATE_SLICES["f_m"]


def test_free_replay_of_the_unmodified_controller_is_bit_identical(lift_log: RecordResult) -> None:
    r = replay(lift_log.path)
    assert r.report["identical"] is True
    assert all(s["max_abs"] == 0.0 for s in r.report["signals"].values())
    again = replay(lift_log.path)
    assert again.values.tobytes() == r.values.tobytes()  # determinism, run to run


def test_a_changed_gain_changes_the_output_and_the_report_says_where(
    lift_log: RecordResult,
) -> None:
    r = replay(lift_log.path, overrides={"K1z": "0.3"})
    assert r.report["identical"] is False
    sig = r.report["signals"]
    assert sig["p"]["max_abs"] == 0.0  # the measurements are the log's
    assert sig["p_d"]["max_abs"] > 1e-4 and sig["p_d"]["first_divergence_tick"] == 1
    per_leg = sig["p_d"]["per_leg"]
    supporting = [leg for leg, s in per_leg.items() if s["first_divergence_tick"] is not None]
    assert "leg 1" in supporting and "leg 5" in supporting
    assert r.report["params"]["K1z"] == 0.3 and r.report["overrides"] == {"K1z": "0.3"}


def test_forced_and_free_agree_on_the_first_ticks(lift_log: RecordResult) -> None:
    free = replay(lift_log.path, overrides={"K1z": "0.3"})
    forced = replay(lift_log.path, mode="forced", overrides={"K1z": "0.3"})
    np.testing.assert_array_equal(forced.values[0], free.values[0])  # both from reset
    # tick 1: both start from the same memory (the logged tick 0 equals the replayed one)
    np.testing.assert_allclose(forced.values[1], free.values[1], rtol=0, atol=1e-12)
    assert not np.allclose(forced.values[-1], free.values[-1], atol=1e-9)  # free drifts


def test_forced_replay_of_the_unmodified_controller_matches_the_log(lift_log: RecordResult) -> None:
    r = replay(lift_log.path, mode="forced")
    assert all(s["max_abs"] < 1e-12 for s in r.report["signals"].values())


def test_replay_cli_writes_a_log_and_a_report(
    lift_log: RecordResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, report = tmp_path / "replayed.mcap", tmp_path / "report.json"
    argv = ["replay", str(lift_log.path), "--set", "K1z=0.3", "--out", str(out)]
    assert main([*argv, "--report", str(report)]) == 0
    assert "differs" in capsys.readouterr().out
    data = json.loads(report.read_text())
    assert data["identical"] is False
    assert data["signals"]["p_d"]["first_divergence_tick"] == 1
    log = open_log(out, strict=True)
    assert log.metadata["replay"]["mode"] == "free"
    assert len(log.metadata["replay"]["source_sha256"]) == 64
    new = log.frame("/controller/state")
    assert len(new) == len(open_log(lift_log.path).frame("/controller/state"))
    # a replay of the replayed log with its own parameters reproduces it
    assert main(["replay", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["identical"] is True


def test_resim_runs_a_new_experiment(lift_log: RecordResult, tmp_path: Path) -> None:
    out = tmp_path / "resim.mcap"
    assert (
        main(
            ["replay", str(lift_log.path), "--mode", "resim", "--set", "K1z=0.3", "--out", str(out)]
        )
        == 0
    )
    log = open_log(out, strict=True)
    params = json.loads(log.metadata["controller"]["params"])
    assert {p["name"]: p["value"] for p in params}["K1z"] == 0.3
    assert len(log.frame("/controller/state")) == len(
        open_log(lift_log.path).frame("/joint_states")
    )


def test_user_controller_from_a_file(lift_log: RecordResult, tmp_path: Path) -> None:
    user = tmp_path / "mine.py"
    user.write_text(
        textwrap.dedent("""
        from asterisk_logs.controllers import ForceDistributionController

        class Halved(ForceDistributionController):
            def force_margin(self, s_z, e_x):
                return 0.5 * super().force_margin(s_z, e_x)
    """)
    )
    r = replay(lift_log.path, reference=f"{user}:Halved")
    assert r.report["signals"]["f_m"]["max_abs"] > 0
    forced = replay(lift_log.path, reference=f"{user}:Halved", mode="forced")
    logged = replay(lift_log.path, mode="forced")
    np.testing.assert_allclose(
        forced.values[1:, F_M] * 2, logged.values[1:, F_M], rtol=1e-12, atol=1e-15
    )


@pytest.mark.parametrize(
    ("ref", "message"),
    [
        ("no_such_module:Foo", "no_such_module"),
        ("asterisk_logs.controllers:NoSuchClass", "NoSuchClass"),
        ("asterisk_logs.geometry:RobotModel", "RobotModel"),
    ],
)
def test_bad_controller_spec_exits_2(
    lift_log: RecordResult, ref: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["replay", str(lift_log.path), "--controller", ref]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_a_log_without_the_needed_channels_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "empty.mcap"
    with LogWriter(path, topics=("/joint_states",)) as w:
        w.add_metadata("schema", {"version": "1.0"})
    with pytest.raises(ReplayError, match="/controller/state"):
        replay(path)
    assert main(["replay", str(path)]) == 2
    assert "/controller/state" in capsys.readouterr().err


def test_python_api_returns_dataframes(lift_log: RecordResult) -> None:
    r = replay(lift_log.path, overrides={"K1z": "0.3"})
    new = r.frame()
    logged = open_log(lift_log.path).frame("/controller/state")
    assert set(new.columns) == set(logged.columns)
    np.testing.assert_array_equal(new.index, logged.index)
    np.testing.assert_array_equal(new["p_z/leg3"], logged["p_z/leg3"])  # measurements equal
    d = r.diff()
    leg1 = d[["p_d_x/leg1", "p_d_y/leg1", "p_d_z/leg1"]].abs().to_numpy().max()
    assert leg1 == r.report["signals"]["p_d"]["per_leg"]["leg 1"]["max_abs"] > 0
    assert (replay(lift_log.path).diff().abs().to_numpy() == 0).all()


def test_a_log_from_before_a_parameter_existed_replays_as_recorded(
    lift_log: RecordResult,
) -> None:
    """A previous-method log without ``balance_load`` ran the printed eq. (11) term: replay
    rebuilds it with the legacy value; a log that has the parameter keeps its own."""
    inputs = dataclasses.replace(load_inputs(lift_log.path), controller_ref="previous")
    inputs.params.update({"K1": 0.1, "balance_load": 1.0})
    ctl = build_controller(inputs, "previous", {})
    assert isinstance(ctl.params, PreviousParams) and ctl.params.balance_load == 1.0
    del inputs.params["balance_load"]
    ctl = build_controller(inputs, "previous", {})
    assert isinstance(ctl.params, PreviousParams) and ctl.params.balance_load == 0.0
    ctl = build_controller(inputs, "previous", {"balance_load": "1"})
    assert isinstance(ctl.params, PreviousParams) and ctl.params.balance_load == 1.0
    # A log of another controller replayed through this one gets today's default.
    ctl = build_controller(load_inputs(lift_log.path), "previous", {})
    assert isinstance(ctl.params, PreviousParams) and ctl.params.balance_load == 0.0
    ctl = build_controller(load_inputs(lift_log.path), "previous-text", {})
    assert isinstance(ctl.params, PreviousParams) and ctl.params.balance_load == 1.0


def test_a_proposed_log_from_before_the_ramp_and_the_follow_replays_as_printed(
    lift_log: RecordResult,
) -> None:
    """A proposed-method log without ``d_ramp``/``x_follow`` ran eqs. (8)/(9) as printed."""
    inputs = load_inputs(lift_log.path)
    assert inputs.params["d_ramp"] == 200.0 and inputs.params["x_follow"] == 1.0
    ctl = build_controller(inputs, "proposed", {})
    assert isinstance(ctl.params, ProposedParams) and ctl.params.d_ramp == 200.0
    del inputs.params["d_ramp"], inputs.params["x_follow"]
    ctl = build_controller(inputs, "proposed", {})
    assert isinstance(ctl.params, ProposedParams)
    assert ctl.params.d_ramp == 0.0 and ctl.params.x_follow == 0.0


def test_forced_replay_knows_the_start_of_a_ramped_lift(lift_log: RecordResult) -> None:
    """The lift log's 80 ticks all lie in eq. (8)'s ramp (d_ramp = 200): forced replay, which
    restores each tick from the log, reproduces them with the feet's x at tick 0 and each
    tick's samples since (as printed, eq. (8) aims elsewhere in these ticks)."""
    r = replay(lift_log.path, mode="forced")
    assert all(s["max_abs"] < 1e-12 for s in r.report["signals"].values())
    printed = replay(lift_log.path, mode="forced", overrides={"d_ramp": "0", "x_follow": "0"})
    assert printed.diff().abs().to_numpy().max() > 1e-6


def test_gait_parameters_added_later_replay_as_the_log_ran() -> None:
    """A climb logged before free_travel and seat_travel existed ran without them: its gait
    is rebuilt with the legacy values; a log that has them, and the user, set their own."""
    logged = [{"name": "rungs", "value": 2}, {"name": "swing_speed", "value": 0.15}]
    gait = climb_gait(
        make_controller("proposed", default_model()), {"params": json.dumps(logged)}, {}
    )
    assert isinstance(gait, ClimbGait)
    assert gait.gait.seat_travel == 0.0 and gait.gait.free_travel == 0.0 and gait.gait.rungs == 2
    assert gait.gait.squeeze_error == 0.0
    assert (gait.gait.press_still, gait.gait.press_ladder, gait.gait.align_roll) == (0, 0, 0)
    assert (gait.gait.path_search, gait.gait.swing_track, gait.gait.servo_spare) == (0, 0, 0)
    logged.append({"name": "seat_travel", "value": 0.01})
    gait = climb_gait(
        make_controller("proposed", default_model()), {"params": json.dumps(logged)}, {}
    )
    assert isinstance(gait, ClimbGait) and gait.gait.seat_travel == 0.01
    assert gait.gait.free_travel == 0.0
    gait = climb_gait(
        make_controller("proposed", default_model()),
        {"params": json.dumps(logged)},
        {"free_travel": "0.004"},
    )
    assert isinstance(gait, ClimbGait) and gait.gait.free_travel == 0.004


def _as_schema_1_0(src: Path, out: Path, cut: int = 6) -> Path:
    """The log at ``src`` as schema 1.0 wrote it: /controller/state without the 6 role bytes
    (``cut``: other numbers of bytes make messages of no known layout)."""
    log = open_log(src)
    v10 = schema.CONTROLLER_STATE.message_size - cut
    assert schema.CONTROLLER_STATE_1_0.message_size == schema.CONTROLLER_STATE.message_size - 6
    with LogWriter(out, topics=()) as w:
        for topic in log.topics:
            w.add_channel(topic)
        for name, data in log.metadata.items():
            w.add_metadata(name, {**data, "version": "1.0"} if name == "schema" else data)
        w.add_attachment("geometry.toml", "application/toml", log.attachment("geometry.toml"), 0)
        for topic in log.topics:
            payloads = log.payloads(topic)
            for t, payload in zip(log.times(topic), payloads, strict=True):
                data = bytes(payload)
                w.write(topic, int(t), data[:v10] if topic == "/controller/state" else data)
    return out


def test_a_schema_1_0_log_loads_views_and_replays(
    lift_log: RecordResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    old = _as_schema_1_0(lift_log.path, tmp_path / "v10.mcap")
    new = open_log(lift_log.path).frame("/controller/state")
    frame = open_log(old).frame("/controller/state")
    assert "f_m/leg0" in frame.columns and not any(c.startswith("role/") for c in frame.columns)
    pd.testing.assert_frame_equal(frame, new[frame.columns])
    assert replay(old).report["identical"]
    assert main(["view", str(old), "--save", str(tmp_path / "v10.rrd")]) == 0
    assert main(["replay", str(old), "--out", str(tmp_path / "r10.mcap")]) == 0
    assert "Traceback" not in capsys.readouterr().err


def test_state_messages_of_an_unknown_layout_exit_2_from_view_and_replay(
    lift_log: RecordResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    odd = _as_schema_1_0(lift_log.path, tmp_path / "odd.mcap", cut=10)
    assert main(["view", str(odd), "--save", str(tmp_path / "odd.rrd")]) == 2
    assert main(["replay", str(odd), "--out", str(tmp_path / "r.mcap")]) == 2
    err = capsys.readouterr().err
    assert err.count("/controller/state messages are not the asterisk-logs layout") == 2
    assert "Traceback" not in err
