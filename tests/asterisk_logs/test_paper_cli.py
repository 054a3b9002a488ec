"""Tests of ``asterisk paper``: a fresh run and its files, --log, --check, bad input exits 2."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest

from asterisk_logs.analysis.paper import PaperReport, Row
from asterisk_logs.cli import main
from asterisk_logs.cli import paper as paper_cli
from asterisk_logs.geometry import RobotModel


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def logs(model: RobotModel, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Paper-lift logs of both methods, and a hold log."""
    from asterisk_logs.controllers import make_controller  # noqa: PLC0415
    from asterisk_logs.scenarios import Scenario, prepare  # noqa: PLC0415
    from recorder.simulated import record_sim  # noqa: PLC0415

    folder = tmp_path_factory.mktemp("paper-cli")
    out = {}
    for method in ("proposed", "previous"):
        ctl = make_controller(method, model)
        scenario, runner = prepare("paper-lift", ctl, model.ladder.rung_spacing_m)
        out[method] = folder / f"{method}.mcap"
        record_sim(model, runner, method, scenario, out[method])
    out["hold"] = folder / "hold.mcap"
    hold = Scenario("hold", (0.0,) * 10, 10, 10)
    record_sim(model, make_controller("proposed", model), "proposed", hold, out["hold"])
    return out


@pytest.fixture(scope="module")
def fresh(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, Path, dict[str, object]]:
    """``asterisk paper --out DIR --json`` once: exit code, DIR, printed JSON."""
    out = tmp_path_factory.mktemp("paper-out") / "report"
    buf = io.StringIO()  # capsys is per test; this fixture is per module
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        code = main(["paper", "--out", str(out), "--json"])
    return code, out, json.loads(buf.getvalue())


def test_a_fresh_run_writes_the_report_and_figures(
    fresh: tuple[int, Path, dict[str, object]],
) -> None:
    code, out, printed = fresh
    assert code == 0  # it ran, whatever the rows say
    assert sorted(p.name for p in out.iterdir()) == [
        "paper-fig10.png",
        "paper-fig9.png",
        "report.json",
        "report.md",
    ]
    assert json.loads((out / "report.json").read_text()) == printed
    text = (out / "report.md").read_text()
    assert "![Fig. 9 reproduced: proposed method](paper-fig9.png)" in text
    rows = printed["rows"]
    assert isinstance(rows, list) and len(rows) == 20


def test_logs_give_the_fresh_runs_rows(
    capsys: pytest.CaptureFixture[str],
    logs: dict[str, Path],
    fresh: tuple[int, Path, dict[str, object]],
) -> None:
    code, out, _ = _run(
        capsys, "paper", "--log", str(logs["previous"]), "--log", str(logs["proposed"]), "--json"
    )
    assert code == 0
    got = json.loads(out)
    want = fresh[2]
    assert isinstance(want["rows"], list)
    assert [(r["key"], r["passed"]) for r in got["rows"]] == [
        (r["key"], r["passed"]) for r in want["rows"]
    ]


def test_check_exits_1_on_a_failed_row_only(
    capsys: pytest.CaptureFixture[str], logs: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    argv = ("paper", "--log", str(logs["proposed"]), "--log", str(logs["previous"]))
    code, out, _ = _run(capsys, *argv)
    assert code == 0
    assert "FAIL" in out  # today's runs fail rows; without --check that is still exit 0
    code, _, _ = _run(capsys, *argv, "--check")
    assert code == paper_cli.EXIT_FAILED_ROWS == 1

    def report_of(*verdicts: bool | None) -> PaperReport:
        rows = [
            Row(f"r{i}", "proposed", "IV-D", "c", "p", "o", "t", v) for i, v in enumerate(verdicts)
        ]
        return PaperReport(rows, {})

    for verdicts, want in (((True, None), 0), ((True, False, None), 1), ((None,), 0)):
        monkeypatch.setattr(paper_cli, "paper_report", lambda *_, v=verdicts: report_of(*v))
        code, _, _ = _run(capsys, *argv, "--check", "--markdown")
        assert code == want, verdicts


def test_one_log_reports_its_method_alone(
    capsys: pytest.CaptureFixture[str], logs: dict[str, Path]
) -> None:
    code, out, _ = _run(capsys, "paper", "--log", str(logs["previous"]), "--markdown")
    assert code == 0
    assert "| previous |" in out and "| proposed |" not in out


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--log", "missing.mcap"], "is not a file"),
        (["--log", "{hold}"], "'hold' log"),
        (["--log", "{proposed}", "--log", "{hold}"], "'hold' log"),
        (["--log", "{proposed}", "--log", "{proposed}"], "both ran proposed"),
        (["--log", "{proposed}", "--log", "{previous}", "--log", "{previous}"], "3 --log"),
        (["--log", "{proposed}", "--set", "b2=0"], "--log with --set"),
        (["--log", "{notmcap}"], "not an MCAP"),
        (["--set", "nosuch=1"], "no such controller parameter"),
        (["--set", "other.b2=0"], "no method 'other'"),
        (["--set", "b2=7"], "outside its range"),
        (["--set", "b2"], "not NAME=VALUE"),
        (["--json", "--markdown"], "choose one output format"),
        (["--out", "{nofolder}/x"], "does not exist"),
        (["--out", "{full}"], "not empty"),
    ],
)
def test_bad_input_exits_2_before_any_run(
    capsys: pytest.CaptureFixture[str],
    *,
    logs: dict[str, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    argv: list[str],
    says: str,
) -> None:
    monkeypatch.setattr(paper_cli, "simulate_traces", pytest.fail)  # no simulation may start
    monkeypatch.setattr(paper_cli, "trace_from_log", pytest.fail)  # nor a log be read in full
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    (tmp_path / "notmcap.mcap").write_text("not a log")
    names = {k: str(v) for k, v in logs.items()}
    names |= {
        "notmcap": str(tmp_path / "notmcap.mcap"),
        "nofolder": str(tmp_path / "nofolder"),
        "full": str(tmp_path / "full"),
    }
    code, out, err = _run(capsys, "paper", *(a.format(**names) for a in argv))
    assert code == 2
    assert err.startswith("error: ") and says in err, err
    assert "Traceback" not in err and out == ""


def test_help_has_an_example_and_says_what_it_writes(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["paper", "--help"])
    assert info.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "example: asterisk paper" in out
    assert "writes only --out" in out and "refuses a DIR that is not empty without --force" in out
