"""``view --web`` prints the address that opens the recording and an ssh -L line, and stops its
viewer and removes its temporary file on SIGTERM; ``view --spawn`` never claims a viewer that
died."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

import pytest

from asterisk_logs.cli import main
from asterisk_logs.cli import view as view_cli
from recorder.record import RecordResult
from tests.asterisk_logs.test_cli_viewer import free_port, listening_on

REPO_ROOT = Path(__file__).resolve().parents[2]


def test_web_url_is_the_one_that_opens_the_recording() -> None:
    assert view_cli.web_url(9090, 9876) == (
        "http://127.0.0.1:9090?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A9876%2Fproxy"
    )
    hint = view_cli.ssh_hint(9090, 9876)
    assert hint.startswith("ssh -L 9090:127.0.0.1:9090 -L 9876:127.0.0.1:9876 ")


def _start_web(log: Path, tmp: Path, web: int, grpc: int) -> subprocess.Popen[str]:
    env = {**os.environ, "TMPDIR": str(tmp), "PYTHONPATH": str(REPO_ROOT)}
    cmd = [sys.executable, "-m", "asterisk_logs", "view", str(log), "--web"]
    cmd += ["--web-port", str(web), "--grpc-port", str(grpc)]
    return subprocess.Popen(
        cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp
    )


def test_view_web_serves_prints_the_url_and_cleans_up_on_sigterm(
    tiny_log: RecordResult, tmp_path: Path
) -> None:
    web, grpc = free_port(), free_port()
    proc = _start_web(tiny_log.path, tmp_path, web, grpc)
    try:
        assert proc.stdout is not None
        lines = [proc.stdout.readline() for _ in range(5)]
        url = view_cli.web_url(web, grpc)
        assert lines[1].strip() == url, lines
        assert lines[3].strip().startswith(f"ssh -L {web}:127.0.0.1:{web} -L {grpc}:")
        with urllib.request.urlopen(url, timeout=10) as page:
            assert page.status == 200
        assert listening_on(web) == {"127.0.0.1"} and listening_on(grpc) == {"127.0.0.1"}
        assert len(list(tmp_path.glob("asterisk-view-*"))) == 1
        proc.send_signal(signal.SIGTERM)
        proc.wait(20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    deadline = time.monotonic() + 10
    while (listening_on(web) or listening_on(grpc)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert listening_on(web) == set() and listening_on(grpc) == set()  # the viewer stopped
    assert list(tmp_path.glob("asterisk-view-*")) == []


def test_view_spawn_reports_a_viewer_that_died(
    tiny_log: RecordResult,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    def dies(*args: str, **kwargs: Any) -> subprocess.Popen[Any]:
        return subprocess.Popen([sys.executable, "-c", "raise SystemExit(1)"])

    monkeypatch.setenv("DISPLAY", ":99")  # a display that does not work
    monkeypatch.setattr(view_cli, "spawn_viewer", dies)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    assert main(["view", str(tiny_log.path), "--spawn"]) == 2
    out, err = capsys.readouterr()
    assert "opened" not in out
    assert err.startswith("error: the Rerun viewer exited at once (code 1)") and "--web" in err
    assert list(tmp_path.glob("asterisk-view-*")) == []
