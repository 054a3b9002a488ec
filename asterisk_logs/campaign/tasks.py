"""What one campaign task does inside a worker: one run or one replay, one summary row.

Each task takes data only (JSON text and paths), builds its model and controller itself,
writes its log as ``runs/<run_id>.mcap`` (first under a temporary name, then renamed: a killed
task leaves no half log under the final name) and returns one flat row of scalars. A task
never raises: an exception becomes a ``failed`` row with the error's first line.

The run's metrics are the recorder's summary (``asterisk record --json``: ticks, stop reason,
true rise, fall, rungs climbed) and what the written log says (:func:`log_metrics`: peak E and
|e_z| overall and per leg, peak servo torque, the most saturated servo's share of ticks, with
the definitions of ``asterisk sim``'s summary). A replay's metrics are its report's: identical,
the first divergent tick, the largest |Δ| per signal (``asterisk replay --json``).
"""

from __future__ import annotations

import json
import os
import socket
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from asterisk_logs.geometry import N_LEGS

__all__ = ["TASKS", "first_line", "log_metrics", "replay_row", "run_recording", "run_replay"]

#: A servo counts as at stall from this share of its stall torque (as ``asterisk sim``).
STALL_SHARE = 0.98
#: Subfolder of a campaign folder that holds its logs.
RUNS_FOLDER = "runs"

Row = dict[str, Any]


def first_line(err: BaseException) -> str:
    """The error's first line, with its type (what a failed row keeps)."""
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0] if text else ''}".rstrip(": ")


def _paths(runs_dir: str, run_id: str) -> tuple[Path, Path]:
    out = Path(runs_dir) / f"{run_id}.mcap"
    return out, out.with_name(f".{run_id}.part.mcap")


def _finish(row: Row, run_id: str, t0: float, log: Path | None) -> Row:
    row["run_id"] = run_id
    row["wall_s"] = round(time.perf_counter() - t0, 3)
    row["log"] = None if log is None else f"{RUNS_FOLDER}/{log.name}"
    row["host"] = socket.gethostname()
    return row


def _scalars(summary: dict[str, Any]) -> Row:
    """The summary's scalar entries (nested records stay in the log)."""
    return {
        k: v for k, v in summary.items() if v is None or isinstance(v, str | int | float | bool)
    }


def log_metrics(path: str | Path) -> Row:
    """Peak E and |e_z| [mm] overall and per leg, peak servo torque [N·m] and the most
    saturated servo's share of ticks, read from a written log."""
    from asterisk_logs.log.load import open_log  # noqa: PLC0415
    from asterisk_logs.log.model import recorded_model  # noqa: PLC0415

    log = open_log(path)
    row: Row = {}
    if len(log.times("/controller/state")):
        state = log.records("/controller/state")
        E = np.asarray(state["e_norm"], dtype=float).reshape(len(state), N_LEGS)
        e_z = np.abs(np.asarray(state["e"], dtype=float).reshape(len(state), N_LEGS, 3)[:, :, 2])
        row["peak_E_mm"] = round(float(E.max()) * 1e3, 3)
        row["peak_ez_mm"] = round(float(e_z.max()) * 1e3, 3)
        row["peak_E_leg"] = int(np.unravel_index(np.argmax(E), E.shape)[1])
        for leg in range(N_LEGS):
            row[f"peak_E_mm_leg{leg}"] = round(float(E[:, leg].max()) * 1e3, 3)
    joints = log.frame("/joint_states")
    effort = joints[[c for c in joints.columns if c.startswith("effort/")]].to_numpy(float)
    if effort.size:
        stall = recorded_model(log).stall_torque_nm
        row["peak_torque_Nm"] = round(float(np.abs(effort).max()), 3)
        at_stall = np.abs(effort) >= STALL_SHARE * stall
        row["saturated_servo_max_fraction"] = round(float(at_stall.mean(axis=0).max()), 4)
    return row


def run_recording(payload: str, run_id: str, runs_dir: str) -> Row:
    """Record the run a RunSpec's JSON describes into ``runs_dir/<run_id>.mcap``; its row."""
    t0 = time.perf_counter()
    out, part = _paths(runs_dir, run_id)
    try:
        from asterisk_logs.run import RunSpec  # noqa: PLC0415
        from recorder.backends import record  # noqa: PLC0415

        spec = RunSpec.from_json(payload)
        part.unlink(missing_ok=True)
        result = record(spec, part)
        os.replace(part, out)
        row = {"status": "done", "error": None, **_scalars(result.summary), **log_metrics(out)}
    except Exception as err:  # a failing run is a result, never the campaign's end
        part.unlink(missing_ok=True)
        return _finish({"status": "failed", "error": first_line(err)}, run_id, t0, None)
    return _finish(row, run_id, t0, out)


def replay_row(report: dict[str, Any]) -> Row:
    """A replay report as one row: identical, first divergent tick (any signal), the signal
    that diverged first, and the largest |Δ| of each signal (SI: m, rad, 1)."""
    signals: dict[str, Any] = report["signals"]
    firsts = {
        n: s["first_divergence_tick"]
        for n, s in signals.items()
        if s["first_divergence_tick"] is not None
    }
    first = min(firsts.values()) if firsts else None
    row: Row = {
        "identical": bool(report["identical"]),
        "diverged": first is not None,
        "first_divergence_tick": first,
        "first_divergent_signal": (
            None if first is None else min(n for n, t in firsts.items() if t == first)
        ),
        "ticks": int(report["ticks"]),
        "controller_used": str(report["controller"]),
    }
    if "phases_and_roles_identical" in report:
        row["phases_and_roles_identical"] = bool(report["phases_and_roles_identical"])
    for name, s in signals.items():
        row[f"max_abs_{name}"] = float(s["max_abs"])
    return row


def run_replay(payload: str, run_id: str, runs_dir: str) -> Row:
    """Replay a log through a controller (the payload: log, controller, overrides, mode,
    tolerance), write the replay as ``runs_dir/<run_id>.mcap`` and its full report beside it
    as ``<run_id>.report.json``; its row."""
    t0 = time.perf_counter()
    out, part = _paths(runs_dir, run_id)
    try:
        from replay.output import write_replay_log  # noqa: PLC0415
        from replay.replay import replay  # noqa: PLC0415

        job = json.loads(payload)
        result = replay(
            job["log"], job["controller"], job["overrides"], job["mode"], job["tolerance"]
        )
        assert result.inputs is not None  # replay() always keeps its inputs
        part.unlink(missing_ok=True)
        write_replay_log(result.inputs, result, part)
        os.replace(part, out)
        report_path = out.with_name(f"{run_id}.report.json")
        report_path.write_text(json.dumps(result.report, indent=1) + "\n")
        row = {"status": "done", "error": None, **replay_row(result.report)}
    except Exception as err:  # a failing replay is a result, never the end
        part.unlink(missing_ok=True)
        return _finish({"status": "failed", "error": first_line(err)}, run_id, t0, None)
    return _finish(row, run_id, t0, out)


#: Job kind -> the task that runs it (what a worker imports by name).
TASKS: dict[str, Callable[[str, str, str], Row]] = {
    "run": run_recording,
    "replay": run_replay,
}
