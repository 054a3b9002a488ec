"""Tests of asterisk_logs.cli: verbs called through main(), exit codes, errors, help."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from importlib import resources
from pathlib import Path

import pytest

from asterisk_logs.cli import main

REPO_ROOT = Path(__file__).resolve().parents[2]


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_analyze_forces_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(capsys, "analyze", "forces", "--l", "300", "--d", "100", "--json")
    assert code == 0
    assert err == ""
    rep = json.loads(out)
    assert rep["F1_deg"] == pytest.approx([20.3, 73.3], abs=0.05)
    assert rep["F2_deg"] == pytest.approx([-73.3, -20.3], abs=0.05)
    assert rep["paper"] == {"F1_deg": [20.3, 73.3], "F2_deg": [-73.3, -20.3]}
    assert len(rep["rows"]) == 9
    assert rep["mass_kg"] == 2.6


def test_analyze_forces_other_spacing(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "analyze", "forces", "--l", "250", "--d", "100", "--json")
    assert code == 0
    rep = json.loads(out)
    # atan((d / l) / alpha) for alpha = 0.9 and 0.1
    assert rep["F1_deg"] == pytest.approx([23.96, 75.96], abs=0.01)
    assert "paper" not in rep


def test_analyze_forces_table(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "analyze", "forces")
    assert code == 0
    assert "Equations (1)-(4)" in out
    assert re.search(r"F1_deg\s+20\.3\s+73\.3\s+20\.3\s+73\.3", out)


def test_analyze_support_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "analyze", "support", "--json")
    assert code == 0
    rep = json.loads(out)
    rows = rep["table_I"]["rows"]
    assert [r["l_mm"] for r in rows] == [250, 300, 340]
    assert rows[1]["paper_upper_deg"] == [2.3, 88.5]
    assert rows[1]["upper_deg"] == pytest.approx([2.3, 88.5], abs=5.0)
    assert rep["table_II"]["hooking"] == "both sides"


def test_analyze_torque_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "analyze", "torque", "--json")
    assert code == 0
    rep = json.loads(out)
    assert rep["rows"][0]["alpha"] == 0.9
    assert rep["rows"][-1]["alpha"] == 0.1
    assert rep["rows"][-1]["mid_lower_J2_kgfcm"] == pytest.approx(40.2, abs=2.5)
    assert rep["postures_reachable"] is True
    assert rep["limit_kgfcm"]["paper"] == 37.0


def test_analyze_all(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "analyze", "all")
    assert code == 0
    for title in ("Equations (1)-(4)", "Table I", "Table II", "Maximum torque"):
        assert title in out


def test_analyze_all_json_has_every_part(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "analyze", "all", "--json")
    assert code == 0
    assert set(json.loads(out)) == {"forces", "support", "torque"}


def test_controllers_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "controllers", "--json")
    assert code == 0
    rep = json.loads(out)
    assert {"proposed", "previous"} <= set(rep)
    for params in rep.values():
        assert params
        for p in params:
            assert {"name", "value", "unit", "source"} <= set(p)
            assert isinstance(p["unit"], str)
    assert "K1z" in {p["name"] for p in rep["proposed"]}


def test_controllers_override(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "controllers", "proposed", "--set", "K1z=0.25", "--json")
    assert code == 0
    params = {p["name"]: p["value"] for p in json.loads(out)["proposed"]}
    assert params["K1z"] == pytest.approx(0.25)


def _negative_femur(tmp_path: Path) -> str:
    text = resources.files("asterisk_logs").joinpath("data/asterisk.toml").read_text("utf-8")
    text, n = re.subn(r"^femur = \{ value = ", "femur = { value = -", text, flags=re.MULTILINE)
    assert n == 1
    path = tmp_path / "negative.toml"
    path.write_text(text, encoding="utf-8")
    return str(path)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["controllers", "proposed", "--set", "bogus=1"], "bogus"),
        (["controllers", "proposed", "--set", "K1z"], "K1z"),
        (["controllers", "nosuch"], "nosuch"),
        (["controllers", "bad::x"], "bad"),
        (["analyze", "forces", "--l", "-5"], "-5"),
        (["analyze", "forces", "--d", "0"], "--d"),
        (["analyze", "forces", "--geometry", "/nonexistent.toml"], "/nonexistent.toml"),
    ],
)
def test_bad_input_exits_2(
    capsys: pytest.CaptureFixture[str], argv: list[str], needle: str
) -> None:
    code, out, err = _run(capsys, *argv)
    assert code == 2
    assert err.startswith("error:")
    assert needle in err
    assert "Traceback" not in err
    assert out == ""


def test_negative_dimension_geometry_exits_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    for verb in (["analyze", "forces"], ["controllers"], ["calibrate"]):
        code, _, err = _run(capsys, *verb, "--geometry", _negative_femur(tmp_path))
        assert code == 2, verb
        assert err.startswith("error:")
        assert "leg.femur" in err
        assert "Traceback" not in err


def test_calibrate_write_without_fit_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _run(capsys, "calibrate", "--write", "x.toml")
    assert code == 2
    assert "--fit" in err


@pytest.mark.parametrize(
    "argv", [["frobnicate"], [], ["analyze"], ["analyze", "nothing"], ["analyze", "forces", "--l"]]
)
def test_argparse_errors_exit_2(capsys: pytest.CaptureFixture[str], argv: list[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert "usage:" in capsys.readouterr().err


@pytest.mark.parametrize("verb", [[], ["analyze"], ["calibrate"], ["controllers"]])
def test_help_has_example(capsys: pytest.CaptureFixture[str], verb: list[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main([*verb, "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "example:" in out
    assert "asterisk" in out.split("example:", 1)[1]


def test_python_m_runs() -> None:
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    proc = subprocess.run(
        [sys.executable, "-m", "asterisk_logs", "analyze", "forces", "--json"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
        cwd=REPO_ROOT,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["F1_deg"] == pytest.approx([20.3, 73.3], abs=0.05)
