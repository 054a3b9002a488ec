"""Replay runs a user's controller as the control loop does: its own step(), checked."""

from __future__ import annotations

import dataclasses
import re
import struct
import textwrap
from pathlib import Path

import numpy as np
import pytest

from asterisk_logs.cli import main
from asterisk_logs.controllers.state import STATE_SLICES
from asterisk_logs.errors import ControllerError
from asterisk_logs.log import schema
from asterisk_logs.log.load import open_log
from asterisk_logs.log.writer import LogWriter
from recorder.record import RecordResult
from replay import modes
from replay.replay import ReplayError, build_controller, load_inputs, replay

CONTROLLERS = textwrap.dedent("""
    import numpy as np

    from asterisk_logs.controllers import ForceDistributionController


    class Raises(ForceDistributionController):
        def step(self, q, d_move):
            if self._tick >= 6:
                raise ZeroDivisionError("boom\\nsecond line")
            return super().step(q, d_move)


    class NanStep(ForceDistributionController):
        def step(self, q, d_move):
            return super().step(q, d_move) * np.nan


    class Flat(ForceDistributionController):
        def step(self, q, d_move):
            return super().step(q, d_move).ravel()


    class Offset(ForceDistributionController):
        def step(self, q, d_move):
            return super().step(q, d_move) + 0.01


    class Counted(ForceDistributionController):
        calls = 0

        def step(self, q, d_move):
            type(self).calls += 1
            return super().step(q, d_move)


    class NanMargin(ForceDistributionController):
        def force_margin(self, s_z, e_x):
            return super().force_margin(s_z, e_x) * np.nan


    class MarginRaises(ForceDistributionController):
        def force_margin(self, s_z, e_x):
            raise KeyError("no margin")
""")


@pytest.fixture
def user(tmp_path: Path) -> Path:
    path = tmp_path / "user_ctl.py"
    path.write_text(CONTROLLERS)
    return path


MISBEHAVING = [
    ("Raises", "controller Raises (proposed) raised ZeroDivisionError at tick 6: boom"),
    ("NanStep", "controller NanStep (proposed) returned a non-finite command at tick 0"),
    ("Flat", "controller Flat (proposed) returned commands of shape (18,) at tick 0"),
    ("NanMargin", "controller NanMargin (proposed) computed a non-finite f_m[0] = nan at tick 0"),
    ("MarginRaises", "controller MarginRaises (proposed) raised KeyError"),
]


@pytest.mark.parametrize("mode", ["free", "forced"])
@pytest.mark.parametrize("case", MISBEHAVING, ids=[c for c, _ in MISBEHAVING])
def test_a_misbehaving_controller_stops_replay_with_a_clean_error(
    lift_log: RecordResult,
    user: Path,
    mode: str,
    case: tuple[str, str],
    capsys: pytest.CaptureFixture[str],
) -> None:
    cls, message = case
    with pytest.raises(ControllerError, match=re.escape(message)):
        replay(lift_log.path, reference=f"{user}:{cls}", mode=mode)
    argv = ["replay", str(lift_log.path), "--controller", f"{user}:{cls}", "--mode", mode]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err
    assert "Traceback" not in err and "second line" not in err


@pytest.mark.parametrize("mode", ["free", "forced"])
def test_replay_calls_the_overridden_step_once_per_tick(
    lift_log: RecordResult, user: Path, mode: str
) -> None:
    r = replay(lift_log.path, reference=f"{user}:Counted", mode=mode)
    assert type(r.controller).calls == r.report["ticks"] == 80  # type: ignore[attr-defined]
    if mode == "free":  # the same numbers as the float path: bit for bit
        assert r.report["identical"] is True
    else:
        assert all(s["max_abs"] < 1e-12 for s in r.report["signals"].values())


@pytest.mark.parametrize("mode", ["free", "forced"])
def test_commands_a_step_changes_are_compared_with_the_logged_ones(
    lift_log: RecordResult, user: Path, mode: str, tmp_path: Path
) -> None:
    r = replay(lift_log.path, reference=f"{user}:Offset", mode=mode)
    assert r.report["identical"] is False
    returned = r.report["signals"]["q_cmd_returned"]
    assert returned["first_divergence_tick"] == 0
    assert returned["max_abs"] == pytest.approx(0.01, abs=1e-9)
    assert r.report["signals"]["q_cmd"]["max_abs"] == 0.0  # its state record is unchanged
    if mode == "free":  # the replay's log holds the returned commands: it replays identically
        out = tmp_path / "offset.mcap"
        argv = ["replay", str(lift_log.path), "--controller", f"{user}:Offset", "--out", str(out)]
        assert main(argv) == 0
        again = replay(out, reference=f"{user}:Offset")
        assert again.report["identical"] is True


def test_the_builtin_controllers_returned_commands_are_the_logged_ones(
    lift_log: RecordResult,
) -> None:
    inputs = load_inputs(lift_log.path)
    assert inputs.q_requested is not None
    np.testing.assert_array_equal(inputs.q_requested, inputs.values[:, STATE_SLICES["q_cmd"]])
    r = replay(lift_log.path)
    assert r.report["signals"]["q_cmd_returned"]["max_abs"] == 0.0 and r.report["identical"]


def _with_nan_joint(src: Path, out: Path, message: int) -> Path:
    """A copy of ``src`` whose ``message``-th /joint_states has a NaN position (leg 1 J2)."""
    log = open_log(src)
    position = schema.joint_state_layout().offset("position")
    with LogWriter(out, topics=()) as w:
        for topic in log.topics:
            w.add_channel(topic)
        for name, data in log.metadata.items():
            w.add_metadata(name, data)
        w.add_attachment("geometry.toml", "application/toml", log.attachment("geometry.toml"), 0)
        for topic in log.topics:
            payloads = log.payloads(topic)
            for i, (t, payload) in enumerate(zip(log.times(topic), payloads, strict=True)):
                data = bytearray(bytes(payload))
                if topic == "/joint_states" and i == message:
                    struct.pack_into("<d", data, position + 8 * 4, float("nan"))
                w.write(topic, int(t), bytes(data))
    return out


@pytest.mark.parametrize("mode", ["free", "forced"])
def test_a_log_with_a_nan_measurement_is_refused_in_every_mode(
    lift_log: RecordResult, tmp_path: Path, mode: str, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = _with_nan_joint(lift_log.path, tmp_path / "nan.mcap", 30)
    with pytest.raises(ReplayError, match="measurement of tick 30 is not finite"):
        replay(bad, mode=mode)
    assert main(["replay", str(bad), "--mode", mode]) == 2
    err = capsys.readouterr().err
    assert "leg 1 joint 1 = nan" in err and "Traceback" not in err


def test_forced_refuses_nan_measurements_given_through_the_api(lift_log: RecordResult) -> None:
    inputs = load_inputs(lift_log.path)
    q = inputs.q.copy()
    q[5, 2, 0] = np.inf
    bad = dataclasses.replace(inputs, q=q)
    with pytest.raises(ReplayError, match="tick 5 is not finite"):
        modes.forced(bad, build_controller(inputs, None, {}))


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "-1"])
def test_a_tolerance_that_hides_divergences_is_refused(
    lift_log: RecordResult, value: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["replay", str(lift_log.path), f"--tolerance={value}"]) == 2
    err = capsys.readouterr().err
    assert f"tolerance {float(value)!r}" in err and "--tolerance a finite number >= 0" in err
    with pytest.raises(ReplayError, match="tolerance"):
        replay(lift_log.path, tolerance=float(value))


@pytest.mark.parametrize("mode", ["free", "forced"])
@pytest.mark.parametrize("own", [False, True])
def test_replay_reports_its_progress_up_to_every_tick(
    lift_log: RecordResult, user: Path, mode: str, own: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every path (float, vectorised, the user's step) reports ticks done, rising, up to the
    log's length; the replay is the same with a report as without."""
    monkeypatch.setattr(modes, "PROGRESS_EVERY", 16)
    monkeypatch.setattr(modes, "FORCED_BLOCK", 16)
    ref = f"{user}:Counted" if own else None
    seen: list[tuple[int, int]] = []
    r = replay(lift_log.path, reference=ref, mode=mode, progress=lambda d, n: seen.append((d, n)))
    done = [d for d, _ in seen]
    assert done == sorted(done) and done[-1] == seen[-1][1] == r.report["ticks"] == 80
    assert len(done) > 3
    plain = replay(lift_log.path, reference=ref, mode=mode)
    assert plain.values.tobytes() == r.values.tobytes()
