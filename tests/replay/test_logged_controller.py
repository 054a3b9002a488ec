"""A log is data: replaying, resimulating or viewing it never runs code its metadata names."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from asterisk_logs.cli import main
from asterisk_logs.log.load import open_log
from asterisk_logs.log.writer import LogWriter
from recorder.record import RecordResult
from replay.replay import ReplayError, replay

EVIL = textwrap.dedent("""
    from pathlib import Path

    from asterisk_logs.controllers import ForceDistributionController

    Path({marker!r}).write_text("imported")


    class Evil(ForceDistributionController):
        def __init__(self, *args, **kwargs):
            Path({marker!r}).write_text("built")
            super().__init__(*args, **kwargs)
""")


def with_controller_ref(src: Path, out: Path, ref: str) -> Path:
    """A copy of the log at ``src`` whose metadata ``controller.ref`` is ``ref``."""
    log = open_log(src)
    with LogWriter(out, topics=()) as w:
        for topic in log.topics:
            w.add_channel(topic)
        for name, data in log.metadata.items():
            w.add_metadata(name, {**data, "ref": ref} if name == "controller" else data)
        w.add_attachment("geometry.toml", "application/toml", log.attachment("geometry.toml"), 0)
        for topic in log.topics:
            payloads = log.payloads(topic)
            for t, payload in zip(log.times(topic), payloads, strict=True):
                w.write(topic, int(t), bytes(payload))
    return out


@pytest.fixture(params=["absolute", "cwd", "module"])
def evil_log(
    request: pytest.FixtureRequest,
    lift_log: RecordResult,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> tuple[Path, Path, str]:
    """(crafted log, marker file, its ref): evil code that would write the marker if it ran,
    reachable as an absolute path, as a file in the current folder, or as a module on sys.path."""
    marker = tmp_path / "marker"
    code = tmp_path / "code"
    code.mkdir()
    module = f"asterisk_evil_{request.param}"
    (code / "evil.py").write_text(EVIL.format(marker=str(marker)))
    (code / f"{module}.py").write_text(EVIL.format(marker=str(marker)))
    monkeypatch.chdir(code)
    monkeypatch.syspath_prepend(str(code))
    ref = {
        "absolute": f"{code / 'evil.py'}:Evil",
        "cwd": "evil.py:Evil",
        "module": f"{module}:Evil",
    }[request.param]
    return with_controller_ref(lift_log.path, tmp_path / "crafted.mcap", ref), marker, ref


@pytest.mark.parametrize("mode", ["free", "forced", "resim"])
def test_replay_never_runs_the_controller_a_log_names(
    evil_log: tuple[Path, Path, str],
    mode: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    log, marker, ref = evil_log
    out = tmp_path / "out.mcap"
    assert main(["replay", str(log), "--mode", mode, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert not marker.exists()
    assert err.startswith("error: ") and "Traceback" not in err
    assert repr(ref) in err and "not built in" in err
    assert "--controller path/to/file.py:Class" in err
    assert not out.exists()


def test_the_python_api_refuses_it_too(evil_log: tuple[Path, Path, str]) -> None:
    log, marker, _ = evil_log
    for mode in ("free", "forced"):
        with pytest.raises(ReplayError, match="not built in"):
            replay(log, mode=mode)
    assert not marker.exists()


def test_view_and_info_of_such_a_log_run_nothing(
    evil_log: tuple[Path, Path, str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log, marker, _ = evil_log
    assert main(["view", str(log), "--save", str(tmp_path / "v.rrd")]) == 0
    assert main(["info", str(log)]) == 0
    assert not marker.exists()
    assert "Traceback" not in capsys.readouterr().err


def test_the_user_may_choose_the_controller_of_such_a_log(
    lift_log: RecordResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--controller`` is the user's choice of the user's file; the log's ref is then unused."""
    marker = tmp_path / "marker"
    mine = tmp_path / "mine.py"
    mine.write_text(EVIL.format(marker=str(marker)))
    log = with_controller_ref(lift_log.path, tmp_path / "crafted.mcap", "/elsewhere/x.py:X")
    assert main(["replay", str(log), "--controller", f"{mine}:Evil", "--json"]) == 0
    assert marker.read_text() == "built"  # the user's code ran, as the user asked
    assert main(["replay", str(log), "--controller", "proposed"]) == 0
    assert "identical, bit for bit" in capsys.readouterr().out


def test_a_log_naming_a_builtin_controller_replays_without_one(lift_log: RecordResult) -> None:
    assert replay(lift_log.path).report["controller"] == "proposed"
