"""What the verbs print for a person: widths, wording, units, exit codes of failed runs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import pytest

from asterisk_logs.cli import build_parser, main
from asterisk_logs.cli import record as record_cli
from asterisk_logs.cli import replay as replay_cli
from asterisk_logs.cli import sim as sim_cli
from asterisk_logs.cli.common import EXIT_RUN_FAILED, run_exit


def test_controllers_lines_fit_the_terminal(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "100")
    assert main(["controllers"]) == 0
    out = capsys.readouterr().out
    assert max(len(line) for line in out.splitlines()) <= 100
    assert "paper IV-A: docs/controllers.md#j1_hold" in out  # sources shown under each row
    assert "range" in out.splitlines()[1]


def test_controllers_json_has_each_range(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["controllers", "--json"]) == 0
    params = {p["name"]: p for p in json.loads(capsys.readouterr().out)["proposed"]}
    assert params["K1z"]["range"] == [0.0, 1.0]
    assert params["r"]["range"] == [0.001, 0.1]


def _summary(**changes: Any) -> dict[str, Any]:
    s: dict[str, Any] = {
        "scenario": "climb",
        "controller": "proposed",
        "servo": "ideal",
        "fell": False,
        "stop_reason": None,
        "rise_m": 0.3,
        "commanded_rise_m": 0.3,
        "peak_E_mm": [1.0] * 6,
        "peak_ez_mm": [1.0] * 6,
        "hooks_end": [2, 3, 2, -1, 2, 3],
        "sz_active_start": [1, 2],
        "sz_active_end": [1, 2],
        "peak_torque_Nm": 1.0,
        "saturated_fraction": 0.0,
        "sim_time_s": 1.0,
        "wall_s": 1.0,
        "rtf": 1.0,
        "rungs_climbed": 1,
        "gait_stop": "done",
        "hooks_seated_right": None,
        "saturated_servo_max_fraction": 0.0,
    }
    return s | changes


def test_sim_summary_explains_the_hook_check_and_the_rungs() -> None:
    text = sim_cli._text(_summary())
    assert "no at each" not in text
    assert "no lift started after the legs moved, so no hook check" in text
    assert "rung touched at end" in text and "— = touching none" in text
    assert "-1" not in text.split("\n(rung")[0]  # leg 3 touches no rung: shown as —


@pytest.mark.parametrize(
    ("changes", "duration", "code", "said"),
    [
        ({}, None, 0, None),
        ({"gait_stop": "gait fault: leg 2 lost"}, None, EXIT_RUN_FAILED, "gait fault: leg 2"),
        ({"gait_stop": None}, None, EXIT_RUN_FAILED, "tick budget ran out"),
        ({"gait_stop": None}, 0.5, 0, "--duration 0.5 s ended the climb"),
        ({"fell": True, "stop_reason": "body fell 50 mm"}, 0.5, EXIT_RUN_FAILED, "fell 50 mm"),
        ({"fell": True, "stop_reason": "body fell", "rungs_climbed": None}, None, 3, "fell"),
        ({"rungs_climbed": None, "gait_stop": None}, None, 0, None),
    ],
)
def test_a_run_that_failed_exits_3(
    changes: dict[str, Any], duration: float | None, code: int, said: str | None
) -> None:
    note, got = run_exit(_summary(**changes), duration)
    assert got == code
    if said is None:
        assert note is None
    else:
        assert note is not None and said in note


def test_replay_report_names_its_units() -> None:
    signal = {"max_abs": 0.002, "rms": 0.001, "first_divergence_tick": 3}
    report = {
        "mode": "free",
        "source": "a.mcap",
        "ticks": 10,
        "controller": "proposed",
        "identical": False,
        "tolerance": 1e-9,
        "signals": {"p_d": signal, "q_cmd": signal, "s_z": signal},
    }
    lines = replay_cli._text(report, None).splitlines()
    assert "unit" in lines[1]
    rows = {line.split()[0]: line.split() for line in lines[3:6]}
    assert rows["p_d"][1:3] == ["mm", "2"]  # 0.002 m
    assert rows["q_cmd"][1:3] == ["deg", "0.115"]  # 0.002 rad
    assert rows["s_z"][1:3] == ["1", "0.002"]


def test_record_without_a_scenario_says_so(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args: argparse.Namespace = build_parser().parse_args(
        ["record", "--out", str(tmp_path / "x.mcap")]
    )
    note = record_cli._check_args(args, tmp_path / "x.mcap")
    assert args.scenario == "paper-lift"
    assert note is not None and "no --scenario given: recording paper-lift" in note


@pytest.mark.parametrize(
    "verb", ["record", "replay", "view", "demo", "calibrate", "bus", "export", "recover"]
)
def test_help_says_what_is_written_and_whether_it_overwrites(
    verb: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit):
        main([verb, "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "refuse" in out and "--force" in out


class _Gait:
    """What a GaitController declares (asterisk_logs.controllers.capabilities)."""

    name = "fake"
    stop_reason = None
    roles = ()
    gait = None
    params = None
    rungs_climbed = 0

    def drain_events(self) -> list[str]:
        return []


def test_the_climb_bar_counts_ticks_and_rungs_not_the_tick_budget() -> None:
    from asterisk_logs.cli.progress import Progress  # noqa: PLC0415

    gait = _Gait()
    bar = Progress("climb", 14_000, gait, rungs=3)
    event: Any = None
    bar(event)
    gait.rungs_climbed = 1
    bar(event)
    assert bar.bar.total is None and bar.bar.n == 2
    assert "1 of 3 rungs" in str(bar.bar)
    bar.close()
    fixed = Progress("lift", 600)
    assert fixed.bar.total == 600
    fixed.close()


def test_the_fit_reports_each_evaluation(monkeypatch: pytest.MonkeyPatch) -> None:
    import numpy as np  # noqa: PLC0415

    from asterisk_logs.analysis import calibration  # noqa: PLC0415
    from asterisk_logs.geometry import default_model  # noqa: PLC0415

    def two_evaluations(fun: Any, x0: Any, **kwargs: Any) -> Any:
        fun(x0)
        fun(x0)
        return argparse.Namespace(x=np.asarray(x0))

    monkeypatch.setattr(calibration, "least_squares", two_evaluations)
    calls: list[int] = []
    calibration.calibrate(default_model(), samples=5, progress=lambda: calls.append(1))
    assert len(calls) == 2


@pytest.mark.parametrize("verb", ["sim", "analyze", "emulate", "controllers", "info"])
def test_help_of_a_verb_that_writes_nothing_says_so(
    verb: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit):
        main([verb, "--help"])
    assert "writes nothing" in " ".join(capsys.readouterr().out.split())
