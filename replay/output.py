"""Write a replay as a log of the same schema, with provenance, so every tool works on it.

The measurement channels (joint states, /tf, contact forces, events) are copied from the source;
/controller/state and both /joint_commands channels are the replay's. Metadata: the source's
run, geometry and sim records, the replay controller, and ``replay`` (source path and sha256,
controller, overrides, mode); attachments are copied.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from asterisk_logs.controllers.base import controller_record
from asterisk_logs.controllers.footspace import FootSpaceController
from asterisk_logs.controllers.state import ControllerState
from asterisk_logs.kinematics import kinematics
from asterisk_logs.log.encode import INFO, JointStateEncoder, StateEncoder, event_payload
from asterisk_logs.log.writer import LogWriter
from asterisk_logs.run import RUN_SPEC_RECORD
from replay.replay import ReplayInputs, ReplayResult, state_array

__all__ = ["write_replay_log"]

_REPLACED = ("/controller/state", "/joint_commands", "/joint_commands/requested")


def write_replay_log(inputs: ReplayInputs, result: ReplayResult, out: str | Path) -> Path:
    """Write ``result`` as a log at ``out``; returns the path."""
    src = inputs.log
    ctl = result.controller
    k = kinematics(inputs.model)
    raw = state_array(src)
    phases, held = raw["phase"], raw["held"]
    if result.phase is not None:  # a gait: its own phases and roles of the replay
        phases = result.phase
    state_enc = StateEncoder()
    joint_enc = JointStateEncoder()
    replaced: dict[str, list[tuple[int, bytes]]] = {t: [] for t in _REPLACED}
    for t, t_ns in enumerate(inputs.log_time_ns.tolist()):
        state = ControllerState(
            tick=int(inputs.tick[t]),
            values=np.array(result.values[t]),
            f_x1=float(ctl.f_x1) if isinstance(ctl, FootSpaceController) else 0.0,
            f_x2=float(ctl.f_x2) if isinstance(ctl, FootSpaceController) else 0.0,
            e_zsum=float(result.e_zsum[t]),
            d_move=float(inputs.d_move[t]),
            z_ref=float(result.z_ref[t]),
            role=None if result.role is None else tuple(int(r) for r in result.role[t]),
        )
        q_cmd = state.q_cmd if result.commands is None else result.commands[t].reshape(6, 3)
        sent = k.clamp(q_cmd)
        replaced["/controller/state"].append(
            (t_ns, state_enc.encode(t_ns, state, int(phases[t]), bool(held[t])))
        )
        replaced["/joint_commands"].append((t_ns, joint_enc.encode(t_ns, sent, None, None)))
        replaced["/joint_commands/requested"].append(
            (t_ns, joint_enc.encode(t_ns, q_cmd, None, None))
        )
    out = Path(out)
    channels = src.channels()
    with LogWriter(out, topics=()) as writer:
        writer.copy_channels(channels)
        if "/events" not in writer.channels:
            writer.add_channel("/events")
        # Not the source's run description either: this log is a replay of that run through
        # another controller, which the ``replay`` record names.
        for name, meta in src.metadata.items():
            if name not in ("controller", "replay", RUN_SPEC_RECORD):
                writer.add_metadata(name, meta)
        writer.add_metadata("controller", controller_record(ctl, str(result.report["controller"])))
        writer.add_metadata(
            "replay",
            {
                "source": str(result.report["source"]),
                "source_sha256": str(result.report["source_sha256"]),
                "controller": str(result.report["controller"]),
                "overrides": json.dumps(result.report["overrides"]),
                "mode": result.mode,
                "identical": json.dumps(result.report["identical"]),
            },
        )
        for a in src.attachments:
            writer.add_attachment(a.name, a.media_type, bytes(a.data), a.log_time)
        messages: list[tuple[int, int, str, bytes]] = []
        for order, ch in enumerate(channels):
            topic = ch.channel.topic
            if topic in replaced:
                messages += [(t, order, topic, p) for t, p in replaced[topic]]
            else:
                payloads = src.payloads(ch)
                messages += [(t, order, topic, p) for t, p in zip(ch.times, payloads, strict=True)]
        first = inputs.log_time_ns[0] if len(inputs.log_time_ns) else 0
        note = f"replay ({result.mode}) of {result.report['source']} with {ctl.name}"
        messages.append(
            (int(first), len(channels), "/events", event_payload(int(first), INFO, note))
        )
        for t, _, topic, payload in sorted(messages, key=lambda m: (m[0], m[1])):
            writer.write(topic, t, payload)
    return out
