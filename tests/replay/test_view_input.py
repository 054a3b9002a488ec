"""``asterisk view`` refuses bad windows and outputs, and views hostile logs without a traceback."""

from __future__ import annotations

import random
from pathlib import Path

import pytest
from mcap.writer import Writer

from asterisk_logs.cli import main
from asterisk_logs.log.load import open_log
from recorder.record import RecordResult


def craft(
    src: Path,
    out: Path,
    *,
    dup_topic: bool = False,
    geometry: bool = True,
    shuffle: bool = False,
    dup_times: bool = False,
) -> Path:
    """A copy of the log at ``src`` written with the mcap library: a second /joint_states
    channel, no geometry.toml, messages in random order, or a repeated timestamp."""
    log = open_log(src)
    msgs: list[tuple[list[int], int, bytes]] = []
    with open(out, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        for ch in log.channels():
            sch = ch.schema
            assert sch is not None
            sid = w.register_schema(sch.name, sch.encoding, sch.data)
            topic = ch.channel.topic
            ids = [w.register_channel(topic, ch.channel.message_encoding, sid)]
            if dup_topic and topic == "/joint_states":
                ids.append(w.register_channel(topic, ch.channel.message_encoding, sid))
            payloads = log.payloads(ch)
            times = [int(t) for t in ch.times]
            if dup_times and len(times) > 2:
                times[2] = times[1]
            msgs += [(ids, t, p) for t, p in zip(times, payloads, strict=True)]
        for name, data in log.metadata.items():
            w.add_metadata(name, data)
        for a in log.attachments:
            if geometry or a.name != "geometry.toml":
                w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, bytes(a.data))
        if shuffle:
            random.Random(1).shuffle(msgs)
        for ids, t, p in msgs:
            for k, cid in enumerate(ids):
                w.add_message(cid, t + k, p, t + k)
        w.finish()
    return out


@pytest.mark.parametrize(
    "case",
    [
        (["--start", "nan"], "--start nan; give a time [s] from each log's start"),
        (["--end", "inf"], "--end inf; give a time [s]"),
        (["--start", "-5", "--end", "-1"], "--start -5.0; give a time [s]"),
        (["--start", "1e308"], "has no controller state in --start 1e+308 s (80 ticks"),
        (["--start", "100"], "has no controller state in --start 100 s (80 ticks"),
        (["--start", "0.5", "--end", "0.505"], "give a window inside 0-"),
        (["--save", "/nonexistent/v.rrd"], "the folder /nonexistent does not exist"),
        (["--save", "v.txt"], "--save v.txt is not a .rrd file; give FILE.rrd"),
    ],
)
def test_bad_view_arguments_exit_2_with_the_fix(
    lift_log: RecordResult,
    case: tuple[list[str], str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    args, message = case
    monkeypatch.chdir(tmp_path)
    if "--save" not in args:
        args = [*args, "--save", "v.rrd"]
    assert main(["view", str(lift_log.path), *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and "Traceback" not in err
    assert not list(tmp_path.iterdir())


def test_view_save_refuses_an_existing_rrd_without_force(
    lift_log: RecordResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rrd = tmp_path / "v.rrd"
    rrd.write_bytes(b"keep me")
    assert main(["view", str(lift_log.path), "--save", str(rrd)]) == 2
    assert "exists; choose another --save or add --force" in capsys.readouterr().err
    assert rrd.read_bytes() == b"keep me"
    assert main(["view", str(lift_log.path), "--save", str(rrd), "--force"]) == 0
    assert rrd.read_bytes() != b"keep me"


@pytest.mark.parametrize(
    "case",
    [
        ("shuffle", 0, "messages are not in time order; shown sorted"),
        ("dup_times", 0, ""),
        ("dup_topic", 2, "error: "),
        ("no_geometry", 2, "geometry.toml"),
    ],
)
def test_hostile_logs_view_without_a_traceback(
    lift_log: RecordResult,
    case: tuple[str, int, str],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    kind, code, message = case
    options = {
        "shuffle": {"shuffle": True},
        "dup_times": {"dup_times": True},
        "dup_topic": {"dup_topic": True},
        "no_geometry": {"geometry": False},
    }[kind]
    log = craft(lift_log.path, tmp_path / f"{kind}.mcap", **options)  # type: ignore[arg-type]
    assert main(["view", str(log), "--save", str(tmp_path / "v.rrd")]) == code
    err = capsys.readouterr().err
    assert "Traceback" not in err and message in err
