"""Write every channel of a log as a table: one file per channel, named after its topic.

A topic becomes a file name by dropping the outer slashes, joining its levels with ``__`` and
replacing every character outside ``[A-Za-z0-9._-]`` with ``_`` (at most 100 of them). Names
that two channels would share (``/a/b`` and ``/a__b``, ``/x`` and ``/x/``, two channels on one
topic, or names that differ only in case) get the channel id appended (``a__b-ch2``), so no
table overwrites another; ``index.json`` says which file holds which topic and channel.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from asterisk_logs.log.errors import LogFormatError
from asterisk_logs.log.load import Log

__all__ = ["FORMATS", "INDEX", "Exported", "export", "table_names"]

FORMATS = ("parquet", "csv")
#: The file that maps tables to topics.
INDEX = "index.json"
_MAX_NAME = 100
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]")


@dataclass(frozen=True)
class Exported:
    """One table written."""

    topic: str
    channel_id: int
    file: str
    rows: int
    columns: int


def _base(topic: str) -> str:
    name = _UNSAFE.sub("_", topic.strip("/").replace("/", "__"))[:_MAX_NAME]
    return name.lstrip(".") or "root"


def table_names(channels: list[tuple[str, int]]) -> list[str]:
    """A distinct file stem per (topic, channel id), in order; deterministic (module docstring)."""
    bases = [_base(t) for t, _ in channels]
    counts: dict[str, int] = {}
    for b in bases:
        counts[b.lower()] = counts.get(b.lower(), 0) + 1
    used: set[str] = set()
    out = []
    for b, (_, cid) in zip(bases, channels, strict=True):
        name = b
        if counts[b.lower()] > 1:
            name = f"{b}-ch{cid}"
            while name.lower() in used or name.lower() in counts:  # never another's name
                name += "_"
        used.add(name.lower())
        out.append(name)
    return out


def export(log: Log, out: Path, fmt: str, topics: list[str] | None = None) -> list[Exported]:
    """Write the tables of ``log`` (the channels named in ``topics``, default all) into ``out``,
    with ``index.json`` and ``metadata.json``."""
    chosen = topics or log.topics
    names = dict(zip(log.topics, table_names(log.channel_ids()), strict=True))
    written = []
    for topic in chosen:
        frame = log.frame(topic)
        stem = names[topic]
        path = out / f"{stem}.{fmt}"
        frame.columns = [str(c) for c in frame.columns]
        try:
            if fmt == "parquet":
                frame.to_parquet(path)
            else:
                frame.to_csv(path)
        except (ValueError, TypeError, NotImplementedError) as err:  # pyarrow's, too
            raise LogFormatError(
                f"{log.path}: {topic!r} cannot be written as {fmt} ({err})",
                "try --format csv" if fmt == "parquet" else "export another topic",
            ) from err
        ch = log.channel(topic)
        written.append(Exported(ch.topic, ch.id, path.name, len(frame), frame.shape[1]))
    index: dict[str, Any] = {
        "source": str(log.path),
        "tables": [
            {"file": w.file, "topic": w.topic, "channel_id": w.channel_id, "rows": w.rows}
            for w in written
        ],
    }
    (out / INDEX).write_text(json.dumps(index, indent=2) + "\n")
    (out / "metadata.json").write_text(json.dumps(log.info(), indent=2, default=str) + "\n")
    return written
