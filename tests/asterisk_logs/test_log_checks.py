"""What the log reader checks and what recovery keeps: one test per failure mode."""

from __future__ import annotations

import contextlib
import io
import json
import struct
import zlib
from pathlib import Path

import pytest
from mcap.reader import make_reader

from asterisk_logs.cli import main
from asterisk_logs.controllers import make_controller
from asterisk_logs.geometry import default_model
from asterisk_logs.log.errors import LogFormatError
from asterisk_logs.log.load import open_log
from asterisk_logs.log.model import recorded_model
from asterisk_logs.log.read import scan
from asterisk_logs.scenarios import hold
from recorder.simulated import record_sim
from tests.asterisk_logs.log_mutants import crafted, records


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    model = default_model()
    out = tmp_path_factory.mktemp("checks") / "hold.mcap"
    record_sim(model, make_controller("proposed", model), "proposed", hold(3.0), out)
    return out


def _cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def _write(tmp: Path, data: bytes, name: str = "x.mcap") -> Path:
    path = tmp / name
    path.write_bytes(data)
    return path


def _crafted(tmp: Path, name: str) -> Path:
    return dict(crafted(tmp))[name]


def test_the_data_section_crc_is_written_and_valid(log: Path) -> None:
    data = log.read_bytes()
    end = next(r for r in records(data) if r.opcode == 0x0F)  # DataEnd
    (crc,) = struct.unpack_from("<I", data, end.start + 9)
    assert crc != 0 and crc == zlib.crc32(data[: end.start])
    with open(log, "rb") as f:  # the library's own check of it
        from mcap.stream_reader import StreamReader  # noqa: PLC0415

        assert sum(1 for _ in StreamReader(f, validate_crcs=True).records) > 0
    assert _cli(["info", str(log)])[0] == 0


def test_a_flipped_attachment_is_detected_everywhere(log: Path, tmp_path: Path) -> None:
    data = log.read_bytes()
    at = data.find(b"113.2")
    assert at > 0
    bad = _write(tmp_path, data[:at] + b"133.2" + data[at + 5 :])
    code, _, err = _cli(["info", str(bad)])
    assert code == 3 and "geometry.toml" in err and "asterisk recover" in err
    assert _cli(["export", str(bad), "--out", str(tmp_path / "t")])[0] == 2
    with pytest.raises(LogFormatError, match=r"geometry\.toml"):
        recorded_model(open_log(bad, strict=False))
    fixed = tmp_path / "fixed.mcap"
    code, out, _ = _cli(["recover", str(bad), "--out", str(fixed)])
    assert code == 3 and "geometry.toml" in out
    # kept without a CRC: nothing certifies the damaged bytes
    with open(fixed, "rb") as f:
        att = [a for a in make_reader(f).iter_attachments() if a.name == "geometry.toml"]
    assert b"133.2" in att[0].data
    raw = fixed.read_bytes()
    i = raw.find(att[0].data)
    assert raw[i + len(att[0].data) : i + len(att[0].data) + 4] == bytes(4)
    assert _cli(["info", str(fixed)])[0] == 3


def test_a_metadata_flip_is_caught_by_the_data_section_crc(log: Path, tmp_path: Path) -> None:
    data = log.read_bytes()
    at = data.find(b"proposed") + 2
    bad = _write(tmp_path, data[:at] + b"q" + data[at + 1 :])
    code, _, err = _cli(["info", str(bad)])
    assert code == 3 and "data-section CRC" in err and "which one is unknown" in err
    fixed = tmp_path / "fixed.mcap"
    code, out, _ = _cli(["recover", str(bad), "--out", str(fixed)])
    assert code == 3 and "marked as failed: metadata" in out
    assert _cli(["info", str(fixed)])[0] == 3


def test_a_summary_flip_is_detected(log: Path, tmp_path: Path) -> None:
    data = bytearray(log.read_bytes())
    data[-60] ^= 1
    assert _cli(["info", str(_write(tmp_path, bytes(data)))])[0] == 3


def test_messages_before_their_channel_are_counted_and_kept(tmp_path: Path) -> None:
    path = _crafted(tmp_path, "messages before their channel")
    code, _, err = _cli(["info", str(path), "--json"])
    assert code == 3 and "precede its channel record" in err
    assert open_log(path).info()["channels"]["/events"]["count"] == 3
    fixed = tmp_path / "fixed.mcap"
    assert _cli(["recover", str(path), "--out", str(fixed)])[0] == 0
    assert _cli(["info", str(fixed)])[0] == 0
    assert len(open_log(fixed, strict=True).frame("/events")) == 3


def test_unknown_channel_ids_are_reported_and_kept(tmp_path: Path) -> None:
    path = _crafted(tmp_path, "messages of an unknown channel id")
    code, _, err = _cli(["info", str(path)])
    assert code == 3 and "channel id 7" in err
    fixed = tmp_path / "fixed.mcap"
    assert _cli(["recover", str(path), "--out", str(fixed)])[0] == 0
    assert open_log(fixed).info()["channels"]["/recovered/channel_7"]["count"] == 1


def test_two_channels_on_one_topic_stay_two(tmp_path: Path) -> None:
    path = _crafted(tmp_path, "two channels on one topic")
    channels = open_log(path).info()["channels"]
    assert {k: v["count"] for k, v in channels.items()} == {"/events#1": 2, "/events#2": 2}
    with pytest.raises(LogFormatError, match="2 channels carry"):
        open_log(path).frame("/events")
    fixed = tmp_path / "fixed.mcap"
    assert _cli(["recover", str(fixed.with_name("none.mcap")), "--out", str(fixed)])[0] == 2
    assert _cli(["recover", str(path), "--out", str(fixed)])[0] == 0
    assert len(scan(fixed).channels) == 2 and scan(fixed).message_count == 4


def test_export_names_are_unique_and_indexed(tmp_path: Path) -> None:
    path = _crafted(tmp_path, "topics of one file name")
    out = tmp_path / "t"
    assert _cli(["export", str(path), "--format", "csv", "--out", str(out)])[0] == 0
    index = json.loads((out / "index.json").read_text())
    files = {t["file"]: t["topic"] for t in index["tables"]}
    assert len(files) == 4 and set(files.values()) == {
        "/joint_states/",
        "/joint_states",
        "/a/b",
        "/a__b",
    }
    assert all((out / f).exists() for f in files)
    assert _cli(["export", str(path), "--out", str(out)])[0] == 2  # not empty: --force
    assert _cli(["export", str(path), "--out", str(out), "--force"])[0] == 0


@pytest.mark.parametrize("name", ["300-character topic", "topic with NUL"])
def test_export_of_odd_topics(tmp_path: Path, name: str) -> None:
    out = tmp_path / "t"
    assert _cli(["export", str(_crafted(tmp_path, name)), "--out", str(out)])[0] == 0
    (table,) = json.loads((out / "index.json").read_text())["tables"]
    assert len(table["file"]) < 120 and "\x00" not in table["file"]


def test_a_cut_between_records_loses_nothing(log: Path, tmp_path: Path) -> None:
    data = log.read_bytes()
    chunk = [r for r in records(data) if r.opcode == 0x06][-1]
    end = max(r.end for r in records(data) if r.start >= chunk.start and r.opcode == 0x07)
    cut = _write(tmp_path, data[:end])
    assert _cli(["info", str(cut)])[0] == 3
    fixed = tmp_path / "fixed.mcap"
    code, out, _ = _cli(["recover", str(cut), "--out", str(fixed)])
    assert code == 0 and "no message lost" in out
    assert scan(fixed).message_count == scan(log).message_count


def test_a_cut_inside_a_chunk_keeps_what_decodes(log: Path, tmp_path: Path) -> None:
    data = log.read_bytes()
    chunk = max((r for r in records(data) if r.opcode == 0x06), key=lambda r: r.messages)
    cut = _write(tmp_path, data[: chunk.end - (chunk.end - chunk.start) // 4])
    fixed = tmp_path / "fixed.mcap"
    code, out, _ = _cli(["recover", str(cut), "--out", str(fixed)])
    assert code == 3 and "unknown number of messages lost" in out
    kept = scan(fixed)
    before = sum(r.messages for r in records(data) if r.opcode == 0x06 and r.end <= chunk.start)
    assert kept.message_count > before  # the cut chunk's first records
    assert "no CRC to check them" in kept.metadata["recovery"]["unchecked"]
    assert _cli(["info", str(fixed)])[0] == 0


def test_a_flipped_channel_chunk_loses_no_message(log: Path, tmp_path: Path) -> None:
    data = bytearray(log.read_bytes())
    first = next(r for r in records(bytes(data)) if r.opcode == 0x06)  # schemas and channels
    data[first.end - 10] ^= 4
    fixed = tmp_path / "fixed.mcap"
    code, out, _ = _cli(["recover", str(_write(tmp_path, bytes(data))), "--out", str(fixed)])
    assert "no message lost" in out
    assert code == 0
    assert scan(fixed).message_count == scan(log).message_count
    topics = {c.channel.topic for c in scan(log).channels.values()}
    assert {c.channel.topic for c in scan(fixed).channels.values()} == topics  # the summary's


def test_a_flipped_header_magic_reads_everything(log: Path, tmp_path: Path) -> None:
    data = bytearray(log.read_bytes())
    data[3] ^= 1
    bad = _write(tmp_path, bytes(data))
    code, _, err = _cli(["info", str(bad)])
    assert code == 3 and "magic" in err
    fixed = tmp_path / "fixed.mcap"
    _cli(["recover", str(bad), "--out", str(fixed)])
    assert scan(fixed).message_count == scan(log).message_count


def test_recover_refuses_empty_logs_and_existing_outputs(log: Path, tmp_path: Path) -> None:
    short = _write(tmp_path, log.read_bytes()[:2000])
    fixed = tmp_path / "fixed.mcap"
    code, _, err = _cli(["recover", str(short), "--out", str(fixed)])
    assert code == 2 and "nothing was written" in err and not fixed.exists()
    fixed.write_bytes(b"keep me")
    assert _cli(["recover", str(log), "--out", str(fixed)])[0] == 2
    assert fixed.read_bytes() == b"keep me"
    assert _cli(["recover", str(log), "--out", str(fixed), "--force"])[0] == 0


def test_a_huge_declared_chunk_allocates_nothing(log: Path, tmp_path: Path) -> None:
    data = bytearray(log.read_bytes())
    chunk = max((r for r in records(bytes(data)) if r.opcode == 0x06), key=lambda r: r.messages)
    struct.pack_into("<Q", data, chunk.start + 9 + 16, 2**40)
    code, _, err = _cli(["info", str(_write(tmp_path, bytes(data)))])
    assert code == 3 and "beyond the reader's bound" in err


@pytest.mark.parametrize(
    ("name", "needle"),
    [
        ("log_time at and beyond 2^63", "beyond 2^63"),
        ("run.phases not JSON", "run.phases"),
        ("controller.params not JSON", "controller.params"),
    ],
)
def test_hostile_content_is_named(tmp_path: Path, name: str, needle: str) -> None:
    path = _crafted(tmp_path, name)
    code, _, err = _cli(["info", str(path)])
    assert code == 3 and needle in err
    assert _cli(["export", str(path), "--out", str(tmp_path / "t")])[0] == 2


def test_a_bad_events_body_is_a_clean_error(tmp_path: Path) -> None:
    path = _crafted(tmp_path, "bad /events body")
    with pytest.raises(LogFormatError, match="does not decode"):
        open_log(path).frame("/events")


def test_recover_keeps_a_schemaless_channel(tmp_path: Path) -> None:
    path = _crafted(tmp_path, "schemaless channel on an unknown topic")
    fixed = tmp_path / "fixed.mcap"
    assert _cli(["recover", str(path), "--out", str(fixed)])[0] == 0
    (ch,) = scan(fixed).channels.values()
    assert ch.channel.topic == "/mystery" and ch.schema is None
