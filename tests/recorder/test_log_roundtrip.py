"""A recorded log read back: by our loader, by rosbags, by the mcap reader, by Rerun."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from asterisk_logs.log import schema
from asterisk_logs.log.load import LogFormatError, open_log
from asterisk_logs.log.writer import LogWriter
from recorder.record import RecordResult


def _rosbags_messages(path: Path) -> dict[str, list[object]]:
    """Every message of every channel, deserialised by rosbags (independent CDR)."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    out: dict[str, list[object]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for sch in reader.get_summary().schemas.values():  # type: ignore[union-attr]
            if sch.name.startswith("asterisk_msgs/"):
                text = sch.data.decode().split("=" * 80)[0]
                store.register(get_types_from_msg(text, sch.name))
        for sch, channel, message in reader.iter_messages():
            msg = store.deserialize_cdr(message.data, sch.name)
            out.setdefault(channel.topic, []).append(msg)
    return out


def test_every_channel_decodes_with_rosbags_to_our_values(recorded: RecordResult) -> None:
    log = open_log(recorded.path)
    theirs = _rosbags_messages(recorded.path)
    assert set(theirs) == set(schema.SIM_TOPICS)
    frames = log.frames()
    for topic in ("/joint_states", "/joint_commands", "/joint_commands/requested"):
        frame = frames[topic]
        for k, msg in enumerate(theirs[topic]):
            assert list(msg.name) == list(schema.JOINT_NAMES)
            for field in ("position", "velocity", "effort"):
                ours = frame[[f"{field}/{n}" for n in schema.JOINT_NAMES]].iloc[k].to_numpy()
                np.testing.assert_array_equal(ours, np.asarray(getattr(msg, field)))
    state = frames["/controller/state"]
    for k, msg in enumerate(theirs["/controller/state"]):
        assert msg.tick == state["tick"].iloc[k]
        p_z = state[[f"p_z/leg{i}" for i in range(6)]].iloc[k].to_numpy()
        np.testing.assert_array_equal(p_z, np.asarray(msg.p)[2::3])
        s_z = state[[f"s_z/leg{i}" for i in range(6)]].iloc[k].to_numpy()
        np.testing.assert_array_equal(s_z, np.asarray(msg.s_z))
        assert msg.e_zsum == state["e_zsum"].iloc[k] and msg.z_ref == state["z_ref"].iloc[k]
    tf = frames["/tf"]
    for k, msg in enumerate(theirs["/tf"]):
        for t in msg.transforms:
            assert tf[f"{t.child_frame_id}/x"].iloc[k] == t.transform.translation.x
            assert tf[f"{t.child_frame_id}/qw"].iloc[k] == t.transform.rotation.w
    contact = frames["/sim/contact_forces"]
    for k, msg in enumerate(theirs["/sim/contact_forces"]):
        np.testing.assert_array_equal(
            contact[[f"force_z/leg{i}" for i in range(6)]].iloc[k].to_numpy(), msg.force[2::3]
        )
    events = frames["/events"]
    assert [m.msg for m in theirs["/events"]] == list(events["msg"])
    assert any("phase lift" in m for m in events["msg"])


def test_the_controller_state_is_the_controller_s_record(recorded: RecordResult) -> None:
    """Log = what the controller computed: the state frame reproduces ControllerState fields."""
    state = open_log(recorded.path).frame("/controller/state")
    assert list(state["tick"]) == list(range(recorded.outcome.ticks))
    assert list(state["phase"].cat.categories) == ["still", "lift", "settle"]
    assert state["phase"].iloc[0] == "still" and state["phase"].iloc[25] == "lift"
    assert np.all(state["d_move"].iloc[20:50] < 0) and np.all(state["d_move"].iloc[:20] == 0)
    assert state["reachable/leg1"].dtype == bool


def test_mcap_library_reads_it_with_crc_validation(recorded: RecordResult) -> None:
    counts: dict[str, int] = {}
    factory = DecoderFactory()
    with open(recorded.path, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[factory])
        for _, channel, _, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            assert decoded is not None
    info = open_log(recorded.path).info()
    assert counts == {t: c["count"] for t, c in info["channels"].items()}


#: rerun-sdk's CLI, installed beside this Python (a declared dependency).
RERUN = shutil.which(
    "rerun", path=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
)


def test_rerun_checks_and_converts_the_log(recorded: RecordResult, tmp_path: Path) -> None:
    assert RERUN is not None, "the rerun CLI of rerun-sdk is missing"
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    check = subprocess.run(
        [RERUN, "mcap", "check", str(recorded.path)],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        check=False,
    )
    assert check.returncode == 0, check.stdout + check.stderr
    assert "/joint_states" in check.stdout
    rrd = tmp_path / "run.rrd"
    conv = subprocess.run(
        [RERUN, "mcap", "convert", str(recorded.path), "-o", str(rrd)],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        check=False,
    )
    assert conv.returncode == 0, conv.stderr
    import rerun as rr  # noqa: PLC0415

    rows: list[list[float]] = []
    for chunk in rr.chunk.RrdReader(str(rrd)).stream():
        if chunk.entity_path == "/joint_states/position":
            rows += chunk.to_record_batch().column("Scalars:scalars").to_pylist()
    ours = open_log(recorded.path).frame("/joint_states")
    positions = ours[[f"position/{n}" for n in schema.JOINT_NAMES]].to_numpy()
    np.testing.assert_array_equal(np.array(rows), positions)


def test_metadata_and_attachments(recorded: RecordResult) -> None:
    log = open_log(recorded.path)
    meta = log.metadata
    assert meta["schema"]["version"] == schema.SCHEMA_VERSION
    assert meta["run"]["backend"] == "sim" and meta["run"]["scenario"] == "paper-lift"
    assert int(meta["run"]["start_wall_time_ns"]) > 1_600_000_000 * 10**9
    params = {p["name"]: p for p in json.loads(meta["controller"]["params"])}
    assert params["K1z"]["value"] == 0.1 and params["r"]["unit"] == "m"
    assert float(meta["robot_geometry"]["femur_m"]) > 0
    packaged = resources.files("asterisk_logs").joinpath("data/asterisk.toml").read_bytes()
    assert log.attachment("geometry.toml") == packaged
    mujoco.MjModel.from_xml_string(log.attachment("model.mjcf.xml").decode())


def test_time_range_and_topic_filters(recorded: RecordResult) -> None:
    log = open_log(recorded.path, topics=["/joint_states"])
    assert log.topics == ["/joint_states"]
    part = log.frame("/joint_states", start_s=0.1, end_s=0.3)
    assert part["time_s"].between(0.1, 0.3).all() and 10 <= len(part) <= 13
    with pytest.raises(LogFormatError, match="no channel"):
        log.frame("/nope")


def test_another_schema_major_version_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "future.mcap"
    with LogWriter(path) as w:
        w.add_metadata("schema", {"version": "2.0", "name": "asterisk-logs"})
    with pytest.raises(LogFormatError, match=r"schema 2\.0"):
        open_log(path)


def test_unknown_channels_use_the_generic_decoder(tmp_path: Path) -> None:
    """A JointState of other joints does not fit our fixed layout: decoded generically."""
    from asterisk_logs.log.encode import stamp  # noqa: PLC0415

    path = tmp_path / "other.mcap"
    layout = schema.joint_state_layout(names=("a", "b"))
    with LogWriter(path, topics=("/joint_states",)) as w:
        w.add_metadata("schema", {"version": schema.SCHEMA_VERSION})
        for k in range(3):
            sec, nsec = stamp(k * 1000)
            w.write("/joint_states", k * 1000, layout.encode(sec, nsec, [k, 2.0], [0, 0], [1, 1]))
    frame = open_log(path).frame("/joint_states")
    assert list(frame["name[1]"]) == ["b"] * 3
    assert list(frame["position[0]"]) == [0.0, 1.0, 2.0]


def test_our_chunk_writer_matches_the_mcap_library_writer(tmp_path: Path) -> None:
    """The same records through mcap's Writer and through ours read back identically."""
    from mcap.writer import Writer  # noqa: PLC0415

    from asterisk_logs.log.mcap_chunks import ChunkWriter  # noqa: PLC0415

    rng = np.random.default_rng(3)
    messages = [
        (int(c), int(t), rng.bytes(int(n)))
        for c, t, n in zip(
            rng.integers(1, 3, 500),
            np.sort(rng.integers(0, 10**9, 500)),
            rng.integers(0, 300, 500),
            strict=True,
        )
    ]
    outputs = []
    for kind in ("library", "ours"):
        path = tmp_path / f"{kind}.mcap"
        with open(path, "wb") as f:
            w = Writer(f, chunk_size=4096) if kind == "library" else ChunkWriter(f, chunk_size=4096)
            w.start(profile="ros2", library="test")
            s = w.register_schema(name="s", encoding="ros2msg", data=b"int32 a\n")
            for topic in ("/a", "/b"):
                w.register_channel(topic=topic, message_encoding="cdr", schema_id=s)
            w.add_metadata("m", {"k": "v"})
            for c, t, data in messages:
                if kind == "library":
                    w.add_message(channel_id=c, log_time=t, publish_time=t, data=data)
                else:
                    w.add_message(c, t, data)  # type: ignore[call-arg]
            w.add_attachment(create_time=1, log_time=2, name="x", media_type="t", data=b"xyz")
            w.finish()
        with open(path, "rb") as f:
            reader = make_reader(f, validate_crcs=True)
            summary = reader.get_summary()
            assert summary is not None and summary.statistics is not None
            got = [(ch.topic, m.log_time, m.data) for _, ch, m in reader.iter_messages()]
            meta = [(m.name, m.metadata) for m in reader.iter_metadata()]
            att = [(a.name, a.data) for a in reader.iter_attachments()]
            outputs.append((got, meta, att, summary.statistics.channel_message_counts))
    assert outputs[0] == outputs[1]
    assert len(outputs[1][0]) == 500


def test_every_ros2_channel_offers_its_qos_profiles(tmp_path: Path) -> None:
    """The ros2 MCAP profile requires the channel metadata offered_qos_profiles (a YAML list
    of QoS profiles, as rosbag2 writes it)."""
    from mcap.reader import make_reader  # noqa: PLC0415

    from asterisk_logs.cli import main  # noqa: PLC0415

    log = tmp_path / "qos.mcap"
    args = ["record", "--scenario", "hold", "--duration", "0.2", "--out", str(log)]
    assert main([*args, "--no-progress"]) == 0
    with log.open("rb") as f:
        channels = make_reader(f).get_summary().channels.values()  # type: ignore[union-attr]
    assert channels
    for ch in channels:
        qos = ch.metadata["offered_qos_profiles"].splitlines()
        assert qos[0].startswith("- history: ") and "  reliability: 1" in qos
