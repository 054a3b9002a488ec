"""The viewers the CLI starts serve on loopback only (``view --spawn``, ``record --view``)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from asterisk_logs.cli import main
from asterisk_logs.cli import view as view_cli
from recorder.record import RecordResult
from recorder.simulated import record_sim


def listening_on(port: int) -> set[str]:
    """The local addresses with a TCP socket listening on ``port`` (from /proc/net)."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not Path(table).exists():
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, _, port_hex = local.partition(":")
            if state != "0A" or int(port_hex, 16) != port:  # 0A: LISTEN
                continue
            raw = bytes.fromhex(addr)
            if len(raw) == 4:
                found.add(socket.inet_ntop(socket.AF_INET, raw[::-1]))
            else:  # four little-endian 32-bit words
                words = b"".join(raw[i : i + 4][::-1] for i in range(0, 16, 4))
                found.add(socket.inet_ntop(socket.AF_INET6, words))
    return found


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


@pytest.fixture
def started() -> Iterator[list[subprocess.Popen[Any]]]:
    """Viewer processes a test starts; each is stopped (its process group) at the end."""
    procs: list[subprocess.Popen[Any]] = []
    yield procs
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
            p.wait(10)


def _wait_listening(port: int, timeout_s: float = 20.0) -> set[str]:
    deadline = time.monotonic() + timeout_s
    while not (found := listening_on(port)) and time.monotonic() < deadline:
        time.sleep(0.1)
    return found


def test_a_spawned_viewer_listens_on_loopback_only(
    started: list[subprocess.Popen[Any]],
) -> None:
    """The viewer binary with the CLI's arguments; ``--serve-grpc`` opens its server without a
    window, so this runs without a display."""
    port = free_port()
    started.append(view_cli.spawn_viewer("--serve-grpc", port=port))
    assert _wait_listening(port) == {"127.0.0.1"}


def test_view_spawn_starts_the_viewer_on_loopback(
    lift_log_small: RecordResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[list[str]] = []

    def fake_popen(cmd: list[str], **kwargs: Any) -> None:
        calls.append(cmd)

    monkeypatch.setattr(view_cli.subprocess, "Popen", fake_popen)
    monkeypatch.setenv("DISPLAY", ":99")  # --spawn refuses to start without a display
    rrd = tmp_path / "v.rrd"
    assert main(["view", str(lift_log_small.path), "--spawn", "--save", str(rrd)]) == 0
    assert len(calls) == 1 and calls[0][-1] == str(rrd)
    at = calls[0].index("--bind")
    assert calls[0][at + 1] == "127.0.0.1"


def test_record_view_streams_to_a_viewer_on_loopback(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, started: list[subprocess.Popen[Any]]
) -> None:
    """``record --view`` end to end, the viewer started headless (``--serve-grpc`` added)."""
    port = free_port()
    monkeypatch.setattr(view_cli, "VIEWER_PORT", port)
    real_popen = subprocess.Popen

    def headless(cmd: list[str], **kwargs: Any) -> subprocess.Popen[Any]:
        p = real_popen([*cmd, "--serve-grpc"], **kwargs)
        started.append(p)
        return p

    monkeypatch.setattr(view_cli.subprocess, "Popen", headless)
    out = tmp_path / "live.mcap"
    argv = ["record", "--scenario", "hold", "--duration", "0.3", "--out", str(out), "--view"]
    assert main([*argv, "--no-progress"]) == 0
    assert len(started) == 1 and started[0].poll() is None
    assert listening_on(port) == {"127.0.0.1"}


@pytest.fixture(scope="module")
def lift_log_small(tmp_path_factory: pytest.TempPathFactory) -> RecordResult:
    from asterisk_logs.controllers import make_controller  # noqa: PLC0415
    from asterisk_logs.geometry import default_model  # noqa: PLC0415
    from asterisk_logs.scenarios import Scenario  # noqa: PLC0415

    model = default_model()
    out = tmp_path_factory.mktemp("viewer") / "hold.mcap"
    scenario = Scenario("hold", (0.0,) * 10, 10, 10)
    return record_sim(model, make_controller("proposed", model), "proposed", scenario, out)
