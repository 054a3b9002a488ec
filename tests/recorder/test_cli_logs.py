"""asterisk record, info, export, recover from the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from asterisk_logs.cli import main
from recorder.record import RecordResult


def test_record_then_info_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run.mcap"
    argv = ["record", "--scenario", "hold", "--duration", "0.5", "--out", str(out)]
    assert main([*argv, "--controller", "previous", "--set", "K1=0.2"]) == 0
    assert "wrote" in capsys.readouterr().out
    assert main(argv) == 2  # exists
    assert "--force" in capsys.readouterr().err
    assert main(["info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["duration_s"] == pytest.approx(27 * 0.0176)
    assert info["channels"]["/joint_states"] == {
        "count": 28,
        "schema": "sensor_msgs/msg/JointState",
        "rate_hz": pytest.approx(1 / 0.0176, abs=1e-3),
        "channel_id": 1,
    }
    assert info["metadata"]["controller"]["ref"] == "previous"
    params = {p["name"]: p["value"] for p in json.loads(info["metadata"]["controller"]["params"])}
    assert params["K1"] == 0.2


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_export(recorded: RecordResult, tmp_path: Path, fmt: str) -> None:
    out = tmp_path / "tables"
    assert main(["export", str(recorded.path), "--format", fmt, "--out", str(out)]) == 0
    path = out / f"controller__state.{fmt}"
    frame = pd.read_parquet(path) if fmt == "parquet" else pd.read_csv(path, index_col=0)
    assert len(frame) == recorded.outcome.ticks and "s_z/leg3" in frame.columns
    assert (out / "metadata.json").exists() and (out / f"joint_states.{fmt}").exists()


def test_recover_a_complete_file_loses_nothing(
    recorded: RecordResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fixed = tmp_path / "fixed.mcap"
    assert main(["recover", str(recorded.path), "--out", str(fixed), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["complete_input"] and report["messages_lost"] == 0
    assert main(["info", str(fixed)]) == 0


def test_recover_refuses_to_overwrite_its_input(recorded: RecordResult) -> None:
    assert main(["recover", str(recorded.path), "--out", str(recorded.path)]) == 2


def test_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(tmp_path / "nope.mcap")]) == 2
    assert "cannot read" in capsys.readouterr().err
