"""asterisk view: the .rrd holds the expected entities with the log's values; rerun verifies it."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rerun as rr

from asterisk_logs.cli import main
from asterisk_logs.cli.view import rerun_cli
from asterisk_logs.log.load import open_log
from recorder.record import RecordResult


def _scalars(rrd: Path) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for chunk in rr.chunk.RrdReader(str(rrd)).stream():
        batch = chunk.to_record_batch()
        if "Scalars:scalars" in batch.schema.names:
            values = batch.column("Scalars:scalars").to_pylist()
            out.setdefault(chunk.entity_path, []).extend(v[0] for v in values)
    return out


def _entities(rrd: Path) -> set[str]:
    return {chunk.entity_path for chunk in rr.chunk.RrdReader(str(rrd)).stream()}


def test_view_saves_the_paper_figures_for_every_run(
    lift_log: RecordResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    replayed = tmp_path / "k1z.mcap"
    assert main(["replay", str(lift_log.path), "--set", "K1z=0.3", "--out", str(replayed)]) == 0
    rrd = tmp_path / "both.rrd"
    assert main(["view", str(lift_log.path), str(replayed), "--save", str(rrd)]) == 0
    assert str(rrd) in capsys.readouterr().out
    scalars = _scalars(rrd)
    state = open_log(lift_log.path).frame("/controller/state")
    for fig, column in (("fig8", "f_m"), ("fig9", "e_norm"), ("fig10", "e_z")):
        for leg in range(6):
            got = scalars[f"/{fig}/lift/leg{leg}"]
            # lengths on screen in mm, as the CLI's summaries
            np.testing.assert_array_equal(got, state[f"{column}/leg{leg}"].to_numpy() * 1e3)
            assert f"/{fig}/k1z/leg{leg}" in scalars  # the second run, overlaid
    entities = _entities(rrd)
    for path in (
        "/world/rungs",
        "/world/lift/legs",
        "/world/lift/feet/actual",
        "/world/lift/feet/commanded",
        "/world/lift/forces",
        "/world/lift/supporting_direction",
        "/events/lift",
        "/forces/lift/leg3/true_z",
        "/support/s_z/lift/leg0",
        "/joints/lift/leg0/j2/measured",
        "/joints/lift/leg0/j2/commanded",
    ):
        assert path in entities, path
    verify = subprocess.run(
        [rerun_cli(), "rrd", "verify", str(rrd)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "RERUN_ANALYTICS": "0"},
        check=False,
    )
    assert verify.returncode == 0, verify.stderr


def test_view_time_window(lift_log: RecordResult, tmp_path: Path) -> None:
    rrd = tmp_path / "part.rrd"
    assert (
        main(["view", str(lift_log.path), "--start", "0.5", "--end", "1.0", "--save", str(rrd)])
        == 0
    )
    assert 27 <= len(_scalars(rrd)["/fig9/lift/leg3"]) <= 30


def test_view_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["view", str(tmp_path / "missing.mcap")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_demo(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "identical = False" in out and f"rerun {tmp_path / 'demo.rrd'}" in out
    entities = _entities(tmp_path / "demo.rrd")
    assert "/fig8/paper-lift/leg0" in entities and "/fig8/paper-lift-K1z0_3/leg0" in entities


def test_record_streams_the_live_views_in_batches(tmp_path: Path) -> None:
    out, rrd = tmp_path / "run.mcap", tmp_path / "live.rrd"
    argv = ["record", "--scenario", "hold", "--duration", "1", "--out", str(out)]
    assert main([*argv, "--view-save", str(rrd)]) == 0
    scalars = _scalars(rrd)
    state = open_log(out).frame("/controller/state")
    np.testing.assert_array_equal(scalars["/fig9/run/leg3"], state["e_norm/leg3"].to_numpy() * 1e3)
    assert "/world/run/legs" in _entities(rrd)


def test_web_viewer_listens_on_localhost_only(lift_log: RecordResult) -> None:
    import signal  # noqa: PLC0415
    import socket  # noqa: PLC0415
    import sys  # noqa: PLC0415
    import time  # noqa: PLC0415

    import psutil  # noqa: PLC0415

    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": str(root), "RERUN_ANALYTICS": "0"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "asterisk_logs", "view", str(lift_log.path), "--web"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        addresses: set[str] = set()
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not addresses:
            time.sleep(0.5)
            family = [psutil.Process(proc.pid), *psutil.Process(proc.pid).children(recursive=True)]
            for p in family:
                try:
                    for c in p.net_connections(kind="tcp"):
                        if c.status == psutil.CONN_LISTEN:
                            addresses.add(c.laddr.ip)
                except psutil.Error:
                    pass
        assert addresses == {"127.0.0.1"}, addresses
        with socket.create_connection(("127.0.0.1", 9090), timeout=5):
            pass
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)


def test_each_view_of_the_table_is_in_the_blueprint_and_events_keep_their_level(
    lift_log: RecordResult, tmp_path: Path
) -> None:
    from replay.views import LEVELS, VIEWS, blueprint, build_recording  # noqa: PLC0415

    path = _with_events(lift_log.path, tmp_path / "warned.mcap")
    log = open_log(path)
    rec, bp = build_recording([path], [log])

    def shown(node: Any) -> list[tuple[str, str]]:
        if hasattr(node, "origin"):  # a view
            return [(str(node.origin), str(node.name))]
        return [v for child in node.contents for v in shown(child)]

    assert shown(blueprint(["lift"]).root_container) == [(v.origin, v.title) for v in VIEWS]
    rrd = tmp_path / "v.rrd"
    rec.save(rrd, default_blueprint=bp)
    levels: list[str] = []
    for chunk in rr.chunk.RrdReader(str(rrd)).stream():
        batch = chunk.to_record_batch()
        if chunk.entity_path == "/events/warned" and "TextLog:level" in batch.schema.names:
            levels += [v[0] for v in batch.column("TextLog:level").to_pylist()]
    recorded = [LEVELS[int(v)] for v in log.frame("/events")["level"]]
    assert levels == recorded and {"INFO", "WARN", "ERROR"} <= set(levels)


def _with_events(src: Path, out: Path) -> Path:
    """A copy of the log ``src`` with a WARN and an ERROR event added at its first tick."""
    from asterisk_logs.log.encode import ERROR, WARN, event_payload  # noqa: PLC0415
    from asterisk_logs.log.writer import LogWriter  # noqa: PLC0415

    log = open_log(src)
    channels = log.channels()
    messages = [
        (t, topic.channel.topic, p)
        for topic in channels
        for t, p in zip(topic.times, log.payloads(topic), strict=True)
    ]
    t0 = min(t for t, _, _ in messages)
    messages += [
        (t0, "/events", event_payload(t0, WARN, "a warning")),
        (t0, "/events", event_payload(t0, ERROR, "an error")),
    ]
    with LogWriter(out, topics=()) as writer:
        writer.copy_channels(channels)
        for name, meta in log.metadata.items():
            writer.add_metadata(name, meta)
        for a in log.attachments:
            writer.add_attachment(a.name, a.media_type, bytes(a.data), a.log_time)
        for t, topic, payload in sorted(messages, key=lambda m: m[0]):
            writer.write(topic, t, payload)
    return out
