"""``replay --mode resim`` reports against the original log as free and forced replay do."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from asterisk_logs.cli import main
from recorder.record import RecordResult


@pytest.fixture(scope="module")
def short_lift(tmp_path_factory: pytest.TempPathFactory) -> RecordResult:
    from asterisk_logs.controllers import make_controller  # noqa: PLC0415
    from asterisk_logs.geometry import default_model  # noqa: PLC0415
    from asterisk_logs.scenarios import Scenario, paper_lift  # noqa: PLC0415
    from recorder.simulated import record_sim  # noqa: PLC0415

    full = paper_lift(0.3)
    scenario = Scenario("paper-lift", (0.0,) * 10 + full.d_move[200:230], 10, 40)
    model = default_model()
    out = tmp_path_factory.mktemp("resim") / "lift.mcap"
    return record_sim(model, make_controller("proposed", model), "proposed", scenario, out)


def test_resim_of_the_same_controller_is_identical(
    short_lift: RecordResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    report = tmp_path / "r.json"
    argv = ["replay", str(short_lift.path), "--mode", "resim", "--out", str(tmp_path / "x.mcap")]
    assert main([*argv, "--report", str(report), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    written = json.loads(report.read_text())
    assert printed == written
    assert written["mode"] == "resim" and written["identical"] is True
    assert written["ticks"] == written["ticks_source"] == written["ticks_resim"] == 40


def test_resim_with_a_changed_gain_reports_where_it_differs(
    short_lift: RecordResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["replay", str(short_lift.path), "--mode", "resim", "--out", str(tmp_path / "x.mcap")]
    assert main([*argv, "--set", "K1z=0.3", "--report", str(tmp_path / "r.json")]) == 0
    text = capsys.readouterr().out
    assert "resim replay of" in text and "differs" in text and "mm" in text
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["identical"] is False and rep["overrides"] == {"K1z": "0.3"}
    p_d = rep["signals"]["p_d"]
    assert p_d["max_abs"] > 0 and p_d["first_divergence_tick"] is not None
    assert set(p_d["per_leg"]) == {f"leg {i}" for i in range(6)}
    assert rep["signals"]["p"]["max_abs"] > 0  # a new experiment: the measurements differ too


def test_resim_of_a_seeded_log_runs_in_its_drawn_world(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A perturbed run resimulated through the same controller is the same run: the log's
    drawn values rebuild its world (the nominal world would differ from the first tick)."""
    from asterisk_logs.log.load import open_log  # noqa: PLC0415

    log = tmp_path / "seeded.mcap"
    argv = ["record", "--scenario", "hold", "--duration", "0.3", "--seed", "11"]
    assert main([*argv, "--out", str(log), "--no-progress"]) == 0
    capsys.readouterr()
    out = tmp_path / "again.mcap"
    args = ["replay", str(log), "--mode", "resim", "--out", str(out), "--json", "--no-progress"]
    assert main(args) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["identical"] is True
    assert (
        open_log(out).metadata["sim"]["perturbation"]
        == open_log(log).metadata["sim"]["perturbation"]
    )
