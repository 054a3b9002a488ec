"""``--sim NAME=VALUE`` on ``asterisk sim`` and ``asterisk record``: the options reach the
simulated world (a softer servo slope gives larger position errors) and the log."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from asterisk_logs.cli import main
from asterisk_logs.log.load import open_log
from asterisk_logs.run import RunSpec


def _peak_e(capsys: pytest.CaptureFixture[str], *extra: str) -> float:
    argv = ["sim", "paper-lift", "--duration", "2", "--json", "--no-progress", *extra]
    assert main(argv) == 0
    return max(json.loads(capsys.readouterr().out)["peak_E_mm"])


def test_a_softer_slope_in_sim_gives_larger_errors(capsys: pytest.CaptureFixture[str]) -> None:
    default = _peak_e(capsys)
    assert _peak_e(capsys, "--sim", "compliance_slope=32") == default  # the default, given
    assert _peak_e(capsys, "--sim", "compliance_slope=64") > 1.5 * default


def test_record_keeps_the_sim_options_in_the_log(tmp_path: Path) -> None:
    out = tmp_path / "soft.mcap"
    argv = ["record", "--scenario", "hold", "--duration", "0.3", "--out", str(out)]
    assert main([*argv, "--sim", "compliance_slope=64", "--sim", "hook_gap_m=0.002"]) == 0
    spec = RunSpec.from_log(open_log(out).metadata)
    assert dict(spec.backend_options) == {"compliance_slope": "64", "hook_gap_m": "0.002"}
