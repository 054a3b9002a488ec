"""``asterisk info|export|recover``: inspect, convert and rescue logs.

Exit codes: 0 the log is intact (``info``), written (``export``) or rescued whole
(``recover``); 2 an error (``error: ...``: a bad argument, a file that is not an MCAP log, a
damaged log given to ``export``); 3 ``info``: the log is damaged (a failed check, named, with
``asterisk recover`` suggested), ``recover``: messages were lost (how many is said) or a record
that failed its check was kept and marked.
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path
from typing import Any

from asterisk_logs.cli.common import print_json, refuse_overwrite, table, verb_parser
from asterisk_logs.errors import ParameterError

__all__ = ["EXIT_DAMAGED", "EXIT_LOST", "register"]

#: Exit code of ``asterisk info`` for a damaged log.
EXIT_DAMAGED = 3
#: Exit code of ``asterisk recover`` when messages were lost or a failed record was kept.
EXIT_LOST = 3


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``info``, ``export`` and ``recover`` verbs."""
    p = verb_parser(
        sub,
        "info",
        "channels, duration, metadata and checks of a log; exit 3 if damaged (writes nothing)",
        "asterisk info run.mcap",
    )
    p.add_argument("log", help="MCAP log")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=info)

    p = verb_parser(
        sub,
        "export",
        "write every channel of a log as a table into --out (one file per channel, index.json); "
        "refuses a folder that is not empty unless --force",
        "asterisk export run.mcap --format parquet --out run_tables",
    )
    p.add_argument("log", help="MCAP log")
    p.add_argument("--format", choices=("parquet", "csv"), default="parquet")
    p.add_argument("--out", required=True, metavar="DIR", help="directory to write")
    p.add_argument("--topic", action="append", help="only this topic (repeatable)")
    p.add_argument("--force", action="store_true", help="write into a non-empty directory")
    p.set_defaults(func=export)

    p = verb_parser(
        sub,
        "recover",
        "rewrite a damaged or truncated log with everything readable into --out (refuses an "
        "existing file unless --force); exit 3 if messages were lost",
        "asterisk recover broken.mcap --out fixed.mcap",
    )
    p.add_argument("log", help="damaged MCAP log")
    p.add_argument("--out", required=True, metavar="FILE.mcap", help="clean log to write")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=recover)


def info(args: argparse.Namespace) -> int:
    """Run ``asterisk info``."""
    import sys  # noqa: PLC0415

    from asterisk_logs.log.load import LogDamageWarning, open_log  # noqa: PLC0415

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LogDamageWarning)
        log = open_log(args.log)
    data = log.info()
    if args.json:
        print_json(data)
    else:
        print(f"{data['path']}: {data['duration_s']:.3f} s")
        rows = [[t, c["schema"], c["count"], c["rate_hz"]] for t, c in data["channels"].items()]
        print(table(["topic", "schema", "messages", "rate [Hz]"], rows))
        for name, meta in data["metadata"].items():
            shown = {k: (v if len(v) < 60 else v[:57] + "...") for k, v in meta.items()}
            print(f"{name}: {json.dumps(shown)}")
        for a in data["attachments"]:
            print(f"attachment {a['name']} ({a['media_type']}, {a['bytes']} bytes)")
        for note in data["notes"]:
            print(f"note: {note}")
    if log.damage is None:
        return 0
    lost = data["messages_lost"]
    lost_text = "an unknown number of" if lost is None else str(lost)
    print(f"damaged: {log.damage}", file=sys.stderr)
    if log.problems == log.recovered_failed:
        print(
            "recovered from a damaged log: the records marked failed may be wrong", file=sys.stderr
        )
    else:
        print(
            f"{lost_text} messages lost; rescue what is readable: "
            f"asterisk recover {args.log} --out fixed.mcap",
            file=sys.stderr,
        )
    return EXIT_DAMAGED


def export(args: argparse.Namespace) -> int:
    """Run ``asterisk export``."""
    from asterisk_logs.log.export import export as write_tables  # noqa: PLC0415
    from asterisk_logs.log.load import open_log  # noqa: PLC0415

    out = Path(args.out)
    refuse_overwrite(out, args.force)
    log = open_log(args.log, strict=True)
    for topic in args.topic or []:
        log.channel_data(topic)  # an unknown topic fails before anything is written
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ParameterError(
            f"cannot create {out}: {err.strerror}", "choose another --out"
        ) from err
    for w in write_tables(log, out, args.format, args.topic):
        print(f"{w.topic}: {w.rows} rows x {w.columns} columns -> {out / w.file}")
    return 0


def recover(args: argparse.Namespace) -> int:
    """Run ``asterisk recover``."""
    from asterisk_logs.log.recover import recover as rescue  # noqa: PLC0415

    src, dst = Path(args.log), Path(args.out)
    if src.resolve() == dst.resolve():
        raise ParameterError("--out is the damaged file itself", "write to another file")
    refuse_overwrite(dst, args.force)
    if dst.is_dir():
        raise ParameterError(f"--out {dst} is a directory", "give a file name")
    result = rescue(src, dst)
    report: dict[str, Any] = result.report()
    if args.json:
        print_json(report)
        return EXIT_LOST if result.lost_anything else 0
    n = sum(result.messages.values())
    span = f"t = {result.first_ns * 1e-9:.3f}..{result.last_ns * 1e-9:.3f} s"
    if result.damage is None:
        print(f"{src} was intact; rewrote {n} messages ({span}) to {dst}")
    else:
        lost = result.messages_lost
        lost_text = (
            "an unknown number of messages lost (at least one)"
            if lost is None
            else ("no message lost" if lost == 0 else f"{lost} messages lost")
        )
        print(f"{src}: {result.damage}.\nRecovered {n} messages ({span}) into {dst}; {lost_text}")
    for f in result.failed:
        print(f"kept, marked as failed: {f}")
    for u in result.unchecked:
        print(f"kept, marked as not checked: {u}")
    return EXIT_LOST if result.lost_anything else 0
