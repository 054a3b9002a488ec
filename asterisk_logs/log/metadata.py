"""Checks of the metadata values the tools read (docs/log-format.md, "Metadata").

Metadata records are strings; some hold JSON or numbers that replay, resim and view parse. A
log whose values do not have the documented shape (damaged, or written by something else) is
refused by name here, before any tool trips over it. The ``recovery`` record, written by
``asterisk recover``, says what a rescued log holds that could not be checked.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

__all__ = ["RECOVERY", "check_metadata", "parse_json", "recovery_marks"]

#: Name of the metadata record ``asterisk recover`` writes.
RECOVERY = "recovery"


def parse_json(text: str) -> Any:
    """``text`` as JSON, or raise ValueError."""
    return json.loads(text)


def _str_list(value: Any) -> bool:
    return isinstance(value, list) and all(isinstance(v, str) for v in value)


def _unique_str_list(value: Any) -> bool:
    return _str_list(value) and len(set(value)) == len(value)


def _numbers(value: Any) -> bool:
    return isinstance(value, list) and all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in value
    )


def _params(value: Any) -> bool:
    """A list of {"name": str, "value": number-like, ...}."""
    if not isinstance(value, list):
        return False
    for p in value:
        if not isinstance(p, dict) or not isinstance(p.get("name"), str) or "value" not in p:
            return False
        try:
            float(p["value"])
        except (TypeError, ValueError):
            return False
    return True


def _int(text: str) -> bool:
    try:
        int(text)
    except ValueError:
        return False
    return True


#: (record, key) -> (check of the parsed JSON, what it must be).
_JSON: dict[tuple[str, str], tuple[Callable[[Any], bool], str]] = {
    ("run", "phases"): (_unique_str_list, "a JSON list of distinct names"),
    ("run", "d_move_m"): (_numbers, "a JSON list of numbers"),
    ("controller", "params"): (_params, 'a JSON list of {"name", "value"} objects'),
    ("gait", "params"): (_params, 'a JSON list of {"name", "value"} objects'),
    ("gait", "roles"): (_unique_str_list, "a JSON list of distinct names"),
}
_INTS = (
    ("run", "period_ns"),
    ("run", "lift_start"),
    ("run", "lift_end"),
    ("run", "rungs"),
    ("run", "seed"),
)


def check_metadata(metadata: dict[str, dict[str, str]]) -> list[str]:
    """What is wrong with the values the tools read (empty: nothing)."""
    problems = []
    for (record, key), (check, what) in _JSON.items():
        text = metadata.get(record, {}).get(key)
        if text is None:
            continue
        try:
            ok = check(parse_json(text))
        except (ValueError, RecursionError):
            ok = False
        if not ok:
            problems.append(f"metadata {record}.{key} = {text[:40]!r} is not {what}")
    for record, key in _INTS:
        text = metadata.get(record, {}).get(key)
        if text is not None and not _int(text):
            problems.append(f"metadata {record}.{key} = {text[:40]!r} is not an integer")
    return problems


def recovery_marks(metadata: dict[str, dict[str, str]]) -> tuple[list[str], list[str]]:
    """(failed, unchecked) of a recovered log's ``recovery`` record: what carried a failed
    check into the file, and what could not be checked (both empty without the record)."""
    record = metadata.get(RECOVERY)
    if record is None:
        return [], []
    out: list[list[str]] = []
    for key in ("failed", "unchecked"):
        try:
            value = parse_json(record.get(key, "[]"))
        except (ValueError, RecursionError):
            value = None
        if not _str_list(value):
            out.append([f"the recovery record's {key!r} is unreadable"] if key == "failed" else [])
        else:
            out.append(value)
    return out[0], out[1]
