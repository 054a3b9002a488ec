"""The channels of a walked file, resolved: each channel's record (from the data section, else
the summary), its schema and messages, and the messages lost against the statistics."""

from __future__ import annotations

from collections.abc import Callable

from mcap.records import Channel

from asterisk_logs.log.scan import ChannelData, Scan
from asterisk_logs.log.summary import Summary

__all__ = ["count_messages", "resolve_channels"]


def resolve_channels(  # noqa: PLR0917 (what the walk collected)
    out: Scan,
    summary: Summary | None,
    defined: dict[int, Channel],
    by_id: dict[int, ChannelData],
    early: dict[int, int],
    problem: Callable[[str], None],
) -> None:
    """Channels from the data section, else the summary, each with its messages and schema,
    into ``out``; ``problem`` names each inconsistency."""
    if summary is not None:
        for sid, schema in summary.schemas.items():
            if sid not in out.schemas:
                out.schemas[sid] = schema
                out.notes.append(f"schema {schema.name!r} taken from the summary")
        for cid, channel in summary.channels.items():
            if cid not in defined:
                defined[cid] = channel
                early.pop(cid, None)
                out.notes.append(f"channel {channel.topic!r} taken from the summary")
    for cid, channel in sorted(defined.items()):
        data = by_id.pop(cid, None) or ChannelData(channel, None)
        data.channel = channel
        data.schema = out.schemas.get(channel.schema_id)
        if channel.schema_id and data.schema is None:
            problem(
                f"channel {channel.topic!r} refers to schema {channel.schema_id}, which is missing"
            )
        out.channels[cid] = data
    for cid, n in sorted(early.items()):
        if cid in out.channels:
            problem(
                f"{n} messages of {out.channels[cid].channel.topic!r} precede its channel "
                "record (streaming readers drop them)"
            )
    out.unknown = dict(sorted(by_id.items()))
    for cid, data in out.unknown.items():
        problem(f"{len(data.times)} messages of channel id {cid}, which has no record")
    if out.rejected:
        problem(f"{out.rejected} messages with a log time beyond 2^63 ns (not kept)")


def count_messages(
    out: Scan, summary: Summary | None, unknown_loss: bool, problem: Callable[[str], None]
) -> None:
    """Messages lost: exact from the statistics, else what the damage showed."""
    stats = summary.statistics if summary is not None else None
    read = out.message_count + out.rejected
    if stats is not None and stats.message_count:
        if read < stats.message_count:
            problem(
                f"{stats.message_count - read} of the {stats.message_count} messages the "
                "statistics count are missing"
            )
        elif read > stats.message_count:
            problem(f"{read} messages read, the statistics count {stats.message_count}")
        else:
            for cid, n in sorted(stats.channel_message_counts.items()):
                ch = out.channels.get(cid) or out.unknown.get(cid)
                have = len(ch.times) if ch is not None else 0
                if have != n:
                    problem(f"channel {cid}: {have} messages read, the statistics count {n}")
        out.messages_lost = max(stats.message_count - read, 0) + out.rejected
    elif unknown_loss:
        out.messages_lost = None
    else:
        out.messages_lost = (out.messages_lost or 0) + out.rejected
