"""Benchmark of log writing and loading (a script, not a test).

Records a 10-minute log in simulation (34,091 ticks of ``hold``, every channel) and measures in
the same run:

* our write cost per tick (encode + write every channel, timed inside the recorder) against
  mcap-ros2-support's ``Writer`` writing the same messages (as dicts) for ``--ros2-ticks`` ticks;
  targets: >= 5x faster and <= 350 µs per tick;
* our load of the whole log into pandas (one DataFrame per channel) against decoding the same
  file with mcap-ros2-support and with rosbags and building the same frames; target >= 20x
  faster than mcap-ros2-support;
* the log's bytes per minute.

    python benchmarks/log_io.py [--minutes 10] [--ros2-ticks 2000] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from asterisk_logs.backend import CONTROL_PERIOD_NS
from asterisk_logs.controllers import make_controller
from asterisk_logs.geometry import default_model
from asterisk_logs.log.load import open_log
from asterisk_logs.scenarios import hold
from recorder import record as record_module
from recorder.simulated import record_sim

WRITE_RATIO_TARGET = 5.0
WRITE_US_TARGET = 350.0
LOAD_RATIO_TARGET = 20.0


def _record(path: Path, minutes: float) -> tuple[float, int]:
    """Record ``minutes`` of hold; return (µs of the log observer per tick, ticks)."""
    spent = [0.0]
    ticks = [0]
    original = record_module.LogObserver.__call__

    def timed(self: Any, event: Any) -> None:
        t0 = time.perf_counter()
        original(self, event)
        spent[0] += time.perf_counter() - t0
        ticks[0] += 1

    record_module.LogObserver.__call__ = timed  # type: ignore[method-assign]
    try:
        model = default_model()
        record_sim(model, make_controller("proposed", model), "proposed", hold(minutes * 60), path)
    finally:
        record_module.LogObserver.__call__ = original  # type: ignore[method-assign]
    return spent[0] / ticks[0] * 1e6, ticks[0]


def _flatten(prefix: str, value: Any, out: dict[str, Any]) -> None:
    if hasattr(value, "__slots__") or hasattr(value, "__dataclass_fields__"):
        names = getattr(value, "__slots__", None) or list(value.__dataclass_fields__)
        for name in names:
            _flatten(f"{prefix}/{name}" if prefix else name, getattr(value, name), out)
    elif isinstance(value, list | tuple | np.ndarray):
        for i, item in enumerate(value):
            _flatten(f"{prefix}[{i}]", item, out)
    else:
        out[prefix] = value


def _frames_from_rows(rows: dict[str, list[dict[str, Any]]]) -> dict[str, pd.DataFrame]:
    return {t: pd.DataFrame(r) for t, r in rows.items()}


def load_mcap_ros2(path: Path) -> dict[str, pd.DataFrame]:
    """What a user would write with mcap-ros2-support: decode every message, build frames."""
    rows: dict[str, list[dict[str, Any]]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages():
            out: dict[str, Any] = {"log_time_ns": message.log_time}
            _flatten("", decoded, out)
            rows.setdefault(channel.topic, []).append(out)
    return _frames_from_rows(rows)


def load_rosbags(path: Path) -> dict[str, pd.DataFrame]:
    """The same with rosbags' CDR deserialiser."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    rows: dict[str, list[dict[str, Any]]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        for sch in summary.schemas.values():
            if sch.name.startswith("asterisk_msgs/"):
                store.register(get_types_from_msg(sch.data.decode().split("=" * 80)[0], sch.name))
        for sch, channel, message in reader.iter_messages():
            msg = store.deserialize_cdr(message.data, sch.name)
            out: dict[str, Any] = {"log_time_ns": message.log_time}
            _flatten("", msg, out)
            rows.setdefault(channel.topic, []).append(out)
    return _frames_from_rows(rows)


def write_mcap_ros2(path: Path, ticks: int, out: Path) -> float:
    """µs per tick for mcap-ros2-support's Writer writing the first ``ticks`` ticks."""
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        per_tick: dict[int, list[tuple[str, Any, Any]]] = {}
        schemas = {}
        for sch, channel, message, decoded in reader.iter_decoded_messages():
            if channel.topic == "/events":
                continue
            per_tick.setdefault(message.log_time, []).append((channel.topic, sch.name, decoded))
            schemas[sch.name] = sch.data.decode()
            if len(per_tick) > ticks:
                break
    times = sorted(per_tick)[:ticks]
    messages = [(t, per_tick[t]) for t in times]
    as_dicts = [[(topic, name, _to_dict(m)) for topic, name, m in items] for _, items in messages]
    with open(out, "wb") as f:
        writer = Ros2Writer(f)
        registered = {name: writer.register_msgdef(name, text) for name, text in schemas.items()}
        t0 = time.perf_counter()
        for (t, _), items in zip(messages, as_dicts, strict=True):
            for topic, name, msg in items:
                writer.write_message(topic, registered[name], msg, log_time=t, publish_time=t)
        elapsed = time.perf_counter() - t0
        writer.finish()
    return elapsed / len(messages) * 1e6


def _to_dict(value: Any) -> Any:
    if hasattr(value, "__slots__"):
        return {n: _to_dict(getattr(value, n)) for n in value.__slots__}
    if isinstance(value, list | tuple):
        return [_to_dict(v) for v in value]
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--ros2-ticks", type=int, default=2000)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.mcap"
        t0 = time.perf_counter()
        ours_write_us, ticks = _record(path, args.minutes)
        record_s = time.perf_counter() - t0
        size = path.stat().st_size

        t0 = time.perf_counter()
        ours = open_log(path).frames()
        ours_load_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        theirs = load_mcap_ros2(path)
        ros2_load_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        bags = load_rosbags(path)
        rosbags_load_s = time.perf_counter() - t0
        assert {t: len(f) for t, f in ours.items()} == {t: len(f) for t, f in theirs.items()}
        assert len(bags) == len(theirs)
        ros2_write_us = write_mcap_ros2(path, args.ros2_ticks, Path(tmp) / "ros2.mcap")

    minutes = ticks * CONTROL_PERIOD_NS * 1e-9 / 60
    result = {
        "ticks": ticks,
        "messages": sum(len(f) for f in ours.values()),
        "record_wall_s": record_s,
        "write_us_per_tick": {"ours": ours_write_us, "mcap_ros2": ros2_write_us},
        "write_ratio": ros2_write_us / ours_write_us,
        "load_s": {"ours": ours_load_s, "mcap_ros2": ros2_load_s, "rosbags": rosbags_load_s},
        "load_ratio_vs_mcap_ros2": ros2_load_s / ours_load_s,
        "load_ratio_vs_rosbags": rosbags_load_s / ours_load_s,
        "bytes": size,
        "bytes_per_minute": size / minutes,
        "targets": {
            "write_ratio_min": WRITE_RATIO_TARGET,
            "write_us_max": WRITE_US_TARGET,
            "load_ratio_min": LOAD_RATIO_TARGET,
        },
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    ok = lambda good: "meets" if good else "misses"  # noqa: E731
    print(f"{ticks} ticks ({minutes:.1f} min), {result['messages']} messages, {size / 1e6:.1f} MB")
    print(
        f"write: ours {ours_write_us:.0f} µs/tick, mcap-ros2-support {ros2_write_us:.0f} µs/tick "
        f"({args.ros2_ticks} ticks): {result['write_ratio']:.1f}x "
        f"(targets >= {WRITE_RATIO_TARGET:.0f}x: {ok(result['write_ratio'] >= WRITE_RATIO_TARGET)};"
        f" <= {WRITE_US_TARGET:.0f} µs: {ok(ours_write_us <= WRITE_US_TARGET)})"
    )
    print(
        f"load into pandas: ours {ours_load_s:.2f} s, mcap-ros2-support {ros2_load_s:.1f} s "
        f"({result['load_ratio_vs_mcap_ros2']:.0f}x, target >= {LOAD_RATIO_TARGET:.0f}x: "
        f"{ok(result['load_ratio_vs_mcap_ros2'] >= LOAD_RATIO_TARGET)}), rosbags "
        f"{rosbags_load_s:.1f} s ({result['load_ratio_vs_rosbags']:.0f}x)"
    )
    print(f"size: {result['bytes_per_minute'] / 1e6:.2f} MB per minute of log")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
