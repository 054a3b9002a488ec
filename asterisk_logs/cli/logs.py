"""``asterisk info|export|recover``: inspect, convert and rescue logs."""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path
from typing import Any

from asterisk_logs.cli.common import print_json, table, verb_parser
from asterisk_logs.errors import AsteriskError, ParameterError

__all__ = ["register"]

#: Exit code of ``asterisk recover`` when the input had lost data.
EXIT_LOST = 3


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``info``, ``export`` and ``recover`` verbs."""
    p = verb_parser(
        sub, "info", "channels, duration and metadata of a log", "asterisk info run.mcap"
    )
    p.add_argument("log", help="MCAP log")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=info)

    p = verb_parser(
        sub,
        "export",
        "write every channel of a log as a table (one file per channel)",
        "asterisk export run.mcap --format parquet --out run_tables",
    )
    p.add_argument("log", help="MCAP log")
    p.add_argument("--format", choices=("parquet", "csv"), default="parquet")
    p.add_argument("--out", required=True, metavar="DIR", help="directory to write")
    p.add_argument("--topic", action="append", help="only this topic (repeatable)")
    p.set_defaults(func=export)

    p = verb_parser(
        sub,
        "recover",
        "rewrite a damaged or truncated log with everything readable; exit 3 if data was lost",
        "asterisk recover broken.mcap --out fixed.mcap",
    )
    p.add_argument("log", help="damaged MCAP log")
    p.add_argument("--out", required=True, metavar="FILE.mcap", help="clean log to write")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=recover)


def info(args: argparse.Namespace) -> int:
    """Run ``asterisk info``."""
    from asterisk_logs.log.load import open_log  # noqa: PLC0415

    data = open_log(args.log, strict=True).info()
    if args.json:
        print_json(data)
        return 0
    print(f"{data['path']}: {data['duration_s']:.3f} s")
    rows = [[t, c["schema"], c["count"], c["rate_hz"]] for t, c in data["channels"].items()]
    print(table(["topic", "schema", "messages", "rate [Hz]"], rows))
    for name, meta in data["metadata"].items():
        shown = {k: (v if len(v) < 60 else v[:57] + "...") for k, v in meta.items()}
        print(f"{name}: {json.dumps(shown)}")
    for a in data["attachments"]:
        print(f"attachment {a['name']} ({a['media_type']}, {a['bytes']} bytes)")
    return 0


def export(args: argparse.Namespace) -> int:
    """Run ``asterisk export``."""
    from asterisk_logs.log.load import open_log  # noqa: PLC0415

    log = open_log(args.log, strict=True)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ParameterError(
            f"cannot create {out}: {err.strerror}", "choose another --out"
        ) from err
    topics = args.topic or log.topics
    written: dict[str, Any] = {}
    for topic in topics:
        frame = log.frame(topic)
        name = topic.strip("/").replace("/", "__") or "root"
        path = out / f"{name}.{args.format}"
        if args.format == "parquet":
            frame.to_parquet(path)
        else:
            frame.to_csv(path)
        written[topic] = {"file": path.name, "rows": len(frame), "columns": frame.shape[1]}
    (out / "metadata.json").write_text(json.dumps(log.info(), indent=2, default=str) + "\n")
    for topic, w in written.items():
        print(f"{topic}: {w['rows']} rows x {w['columns']} columns -> {out / w['file']}")
    return 0


def recover(args: argparse.Namespace) -> int:
    """Run ``asterisk recover``."""
    import numpy as np  # noqa: PLC0415

    from asterisk_logs.log.scan import scan  # noqa: PLC0415
    from recorder.writer import LogWriter  # noqa: PLC0415

    src, dst = Path(args.log), Path(args.out)
    if src.resolve() == dst.resolve():
        raise ParameterError("--out is the damaged file itself", "write to another file")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = scan(src)
    if s.damage is not None and not s.channels and not s.metadata:
        raise AsteriskError(f"{src}: nothing readable ({s.damage})", "the file cannot be rescued")
    channels = list(s.channels.values())
    with LogWriter(dst, topics=()) as writer:
        writer.copy_channels(channels)
        for name, meta in s.metadata.items():
            writer.add_metadata(name, meta)
        for a in s.attachments:
            writer.add_attachment(a.name, a.media_type, bytes(a.data), a.log_time)
        times = np.concatenate([ch.log_times() for ch in channels]) if channels else np.zeros(0)
        owner = np.concatenate([np.full(len(ch.times), k) for k, ch in enumerate(channels)])
        slot = np.concatenate([np.arange(len(ch.times)) for ch in channels]) if channels else owner
        payloads = [s.payloads(ch) for ch in channels]
        for i in np.argsort(times, kind="stable"):
            ch = channels[int(owner[i])]
            writer.write(ch.channel.topic, int(times[i]), bytes(payloads[int(owner[i])][slot[i]]))
    lost = s.size - s.good_bytes if not s.complete else 0
    messages = {ch.channel.topic: len(ch.times) for ch in channels}
    last_ns = int(times.max()) if len(times) else 0
    report: dict[str, Any] = {
        "out": str(dst),
        "complete_input": s.damage is None,
        "damage": s.damage,
        "bytes_lost_at_end": lost,
        "damaged_chunks": len(s.bad_chunks),
        "messages": messages,
        "last_log_time_ns": last_ns if len(times) else None,
    }
    if args.json:
        print_json(report)
    elif s.damage is None:
        print(f"{src} was complete; rewrote {sum(messages.values())} messages to {dst}")
    else:
        where = f"; {lost} bytes after byte {s.good_bytes} lost" if not s.complete else ""
        print(
            f"{src}: {s.damage}{where}. Recovered "
            f"{sum(messages.values())} messages up to t = {last_ns * 1e-9:.3f} s into {dst}"
        )
    return 0 if s.damage is None else EXIT_LOST
