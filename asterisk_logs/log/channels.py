"""Channels declared outside the log format's own: one :class:`TickChannel` is a new channel.

The recorder registers each declared channel with its ROS 2 message definition and writes what
its ``encode`` returns for every tick of the loop (:class:`~asterisk_logs.loop.TickEvent`);
every reader decodes it through that definition (the loader's generic ROS 2 path, Foxglove,
Rerun, rosbags). The format's own channels (:mod:`asterisk_logs.log.schema`) have fixed layouts
for speed; a declared channel needs none.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from asterisk_logs.errors import ParameterError
from asterisk_logs.log.cdr import CdrWriter
from asterisk_logs.log.schema import TOPICS

if TYPE_CHECKING:
    from asterisk_logs.loop import TickEvent

__all__ = ["TickChannel", "float64_channel"]


@dataclass(frozen=True)
class TickChannel:
    """A channel written every tick: ``topic``, its ``schema_name`` and ROS 2 message
    definition (``msgdef``, ros2msg text), and ``encode(event)`` giving the CDR payload of a
    tick (None: no message that tick)."""

    topic: str
    schema_name: str
    msgdef: str
    encode: Callable[[TickEvent], bytes | None]

    def __post_init__(self) -> None:
        if not self.topic.startswith("/") or self.topic in TOPICS:
            raise ParameterError(
                f"channel topic {self.topic!r}",
                "give a topic starting with / that the log format does not use already",
            )


#: std_msgs/msg/Float64 as ros2msg text.
FLOAT64_MSGDEF = "float64 data\n"


def float64_channel(topic: str, value: Callable[[TickEvent], float | None]) -> TickChannel:
    """A std_msgs/msg/Float64 channel of one number per tick (``value`` None: none that tick)."""

    def encode(event: TickEvent) -> bytes | None:
        v = value(event)
        return None if v is None else CdrWriter().write("d", float(v)).payload()

    return TickChannel(topic, "std_msgs/msg/Float64", FLOAT64_MSGDEF, encode)
