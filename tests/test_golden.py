"""The reference runs of tests/data/golden (tests/golden.py) hold: each golden log replays
through its controller identically, recording it again writes the same messages, and each
``asterisk sim --json`` summary comes out the same (the wall-clock keys aside).

Bit for bit on the BLAS kernel the golden files were written on (``kernel.json``); on another
kernel (``OPENBLAS_CORETYPE``, another CPU) the last bits of a float may differ, so there every
float agrees within ``KERNEL_TOLERANCE`` and everything else exactly. A run recorded here and
now replays bit for bit on any kernel.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader

from asterisk_logs.log.load import open_log
from replay.replay import replay
from tests.golden import (
    CHAOTIC,
    DATA,
    KERNEL_TOLERANCE,
    RUNS,
    SUMMARIES,
    close,
    run_json,
    same_kernel,
    without_wall_clock,
)

#: Metadata that is the recording's moment, not its content.
_MOMENT = ("start_wall_time_ns",)


def _messages(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    """Every message of an MCAP file by topic: (log time, payload), read by mcap itself."""
    out: dict[str, list[tuple[int, bytes]]] = {}
    with path.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append((message.log_time, message.data))
    return out


def _content_of(metadata: dict[str, dict[str, str]]) -> dict[str, Any]:
    """Metadata as content: without the recording's moment, the parameters by name and each
    without its ``source`` text (documentation, not behaviour)."""
    out: dict[str, Any] = {}
    for name, record in metadata.items():
        content: dict[str, Any] = {k: v for k, v in record.items() if k not in _MOMENT}
        if name in ("controller", "gait") and "params" in content:
            content["params"] = {
                p["name"]: {k: v for k, v in p.items() if k != "source"}
                for p in json.loads(content["params"])
            }
        out[name] = content
    return out


def _record(name: str, out: Path) -> dict[str, Any]:
    code, result = run_json([*RUNS[name], "--out", str(out)])
    result.pop("out")
    return {"exit": code, "record": result}


#: Defaults changed on purpose since the golden logs were recorded (docs/gait.md, "Moving a
#: leg"): a log recorded again describes the new value. The golden messages do not depend on
#: them: the 1-rung climb seats every approach at its first try.
CHANGED_DEFAULTS = {"gait": {"search_step": 0.002, "tries": 25}}


@pytest.mark.parametrize("name", sorted(RUNS))
def test_golden_log_replays_identically(name: str) -> None:
    report = replay(DATA / name).report
    assert report.get("phases_and_roles_identical", True)
    if same_kernel():
        assert report["identical"], {k: v["max_abs"] for k, v in report["signals"].items()}
    else:
        assert all(s["max_abs"] <= KERNEL_TOLERANCE for s in report["signals"].values())


@pytest.mark.parametrize("name", sorted(RUNS))
def test_recording_again_writes_the_same_log(name: str, tmp_path: Path) -> None:
    out = tmp_path / name
    golden = json.loads((DATA / f"{name}.json").read_text())
    result = _restrict(_record(name, out), golden)  # summaries may gain fields
    new, old = open_log(out), open_log(DATA / name)
    meta_new, meta_old = _content_of(new.metadata), _content_of(old.metadata)
    # Records and parameters may be added (the golden messages hold their values to the old
    # behaviour); what the golden log has is written the same.
    for record, content in meta_old.items():
        assert record in meta_new, record
        for key, value in content.items():
            if key == "params":
                for param, described in value.items():
                    now = meta_new[record]["params"].get(param)
                    if param in CHANGED_DEFAULTS.get(record, {}):
                        assert now["value"] == CHANGED_DEFAULTS[record][param], (record, param)
                        continue
                    assert now == described, (record, param)
            else:
                assert meta_new[record].get(key) == value, (record, key)
    assert new.topics == old.topics
    if same_kernel():
        assert result == golden
        messages_new, messages_old = _messages(out), _messages(DATA / name)
        assert messages_new.keys() == messages_old.keys()
        for topic, messages in messages_old.items():
            assert messages_new[topic] == messages, topic
        assert replay(out).report["identical"]
        return
    assert close(result, golden)
    for topic in old.topics:
        a, b = new.frame(topic), old.frame(topic)
        assert list(a.columns) == list(b.columns), topic
        np.testing.assert_array_equal(a.index, b.index)
        for column in b.columns:
            if b[column].dtype.kind == "f":
                np.testing.assert_allclose(a[column], b[column], rtol=0, atol=KERNEL_TOLERANCE)
            else:
                assert a[column].tolist() == b[column].tolist(), (topic, column)
    assert replay(out).report["identical"]  # recorded on this kernel: bit for bit


@pytest.mark.parametrize("name", sorted(SUMMARIES))
def test_sim_summary_is_unchanged(name: str) -> None:
    code, summary = run_json(SUMMARIES[name])
    new = {"exit": code, "summary": without_wall_clock(summary)}
    golden: dict[str, Any] = json.loads((DATA / name).read_text())
    if same_kernel():
        assert new == golden
    else:
        assert close(new, golden, None if name in CHAOTIC else KERNEL_TOLERANCE)


def _restrict(value: Any, like: Any) -> Any:
    """``value`` with only the dictionary keys ``like`` has (recursively): what a golden
    summary holds, compared as it was; fields added since are not part of the comparison."""
    if isinstance(value, dict) and isinstance(like, dict):
        return {k: _restrict(value[k], like[k]) if k in value else None for k in like}
    return value
