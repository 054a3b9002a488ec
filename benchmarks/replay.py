"""Benchmark of replay and views on a 10-minute log (a script, not a test).

Records 10 minutes of ``hold`` in simulation (34,091 ticks), then measures in the same run:

* free replay (the controller stepped tick after tick), as a real-time factor; target >= 500x;
* forced replay (vectorised one-step responses), as a real-time factor; target >= 10,000x;
* ``asterisk view`` export (decoding the frames, ``send_columns`` of every series and of the 3D
  robot, saving the .rrd) per tick, against logging per tick with ``rr.log`` (what a user would
  write otherwise; measured on ``--rrlog-ticks`` ticks). The baseline logs only the view's time
  series (Fig. 8-10, s_z, s_x, the measured joints), not the 3D entities, so the ratio is a lower
  bound; target >= 50x faster.

Replay times exclude reading the log (reported separately).

    python benchmarks/replay.py [--minutes 10] [--rrlog-ticks 1000] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import rerun as rr

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from asterisk_logs.backend import CONTROL_PERIOD_NS
from asterisk_logs.log.load import open_log
from replay import replay as rp
from replay.views import LEG_COLORS, build_recording

FREE_TARGET = 500.0
FORCED_TARGET = 10_000.0
VIEW_TARGET = 50.0


def _rr_log_per_tick(path: Path, ticks: int, out: Path) -> float:
    """µs per tick to log the view's time series tick by tick with rr.log (baseline)."""
    log = open_log(path)
    state = log.frame("/controller/state").iloc[:ticks]
    joints = log.frame("/joint_states").iloc[:ticks]
    rec = rr.RecordingStream("baseline")
    columns = []
    for i in range(6):
        for fig, col in (
            ("fig8", "f_m"),
            ("fig9", "e_norm"),
            ("fig10", "e_z"),
            ("support/s_z", "s_z"),
            ("support/s_x", "s_x"),
        ):
            columns.append((f"/{fig}/run/leg{i}", state[f"{col}/leg{i}"].to_numpy()))
            rec.log(f"/{fig}/run/leg{i}", rr.SeriesLines(colors=[LEG_COLORS[i]]), static=True)
        for k in (1, 2, 3):
            name = f"leg{i}/j{k}"
            columns.append((f"/joints/run/{name}/measured", joints[f"position/{name}"].to_numpy()))
    times = state["time_s"].to_numpy()
    t0 = time.perf_counter()
    for t in range(len(state)):
        rec.set_time("time", duration=float(times[t]))
        rec.set_time("tick", sequence=t)
        for entity, values in columns:
            rec.log(entity, rr.Scalars(float(values[t])))
    rec.save(out)
    return (time.perf_counter() - t0) / len(state) * 1e6


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--rrlog-ticks", type=int, default=1000)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "ten.mcap"
        # Recorded in a child process: replay is measured the way a user runs it, in a fresh one.
        root = Path(__file__).resolve().parents[1]
        cmd = [sys.executable, "-m", "asterisk_logs", "record", "--scenario", "hold"]
        cmd += ["--duration", str(args.minutes * 60), "--out", str(path), "--no-progress"]
        env = {**os.environ, "PYTHONPATH": str(root)}
        subprocess.run(cmd, check=True, capture_output=True, env=env)
        t0 = time.perf_counter()
        inputs = rp.load_inputs(path)
        load_s = time.perf_counter() - t0
        ticks = len(inputs.q)
        log_s = ticks * CONTROL_PERIOD_NS * 1e-9

        ctl = rp.build_controller(inputs, None, {})
        t0 = time.perf_counter()
        values, _, _ = rp._free(inputs, ctl)
        free_s = time.perf_counter() - t0
        identical = values.tobytes() == inputs.values.tobytes()

        ctl = rp.build_controller(inputs, None, {})
        t0 = time.perf_counter()
        rp._forced(inputs, ctl)
        forced_s = time.perf_counter() - t0

        log = open_log(path)  # reading the log is not part of either side of the comparison
        t0 = time.perf_counter()
        rec, bp = build_recording([path], [log])
        rec.save(Path(tmp) / "view.rrd", default_blueprint=bp)
        view_us = (time.perf_counter() - t0) / ticks * 1e6
        rrlog_us = _rr_log_per_tick(path, min(args.rrlog_ticks, ticks), Path(tmp) / "base.rrd")

    result: dict[str, Any] = {
        "ticks": ticks,
        "log_s": log_s,
        "load_s": load_s,
        "free_s": free_s,
        "free_rtf": log_s / free_s,
        "free_identical": identical,
        "forced_s": forced_s,
        "forced_rtf": log_s / forced_s,
        "view_us_per_tick": view_us,
        "rr_log_us_per_tick": rrlog_us,
        "view_ratio": rrlog_us / view_us,
        "targets": {
            "free_rtf": FREE_TARGET,
            "forced_rtf": FORCED_TARGET,
            "view_ratio": VIEW_TARGET,
        },
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    ok = lambda good: "meets" if good else "misses"  # noqa: E731
    print(f"{ticks} ticks ({log_s / 60:.1f} min of log), read in {load_s:.2f} s")
    print(
        f"free replay:   {free_s:.2f} s, {result['free_rtf']:.0f}x real time "
        f"(target >= {FREE_TARGET:.0f}x: {ok(result['free_rtf'] >= FREE_TARGET)}), "
        f"bit-identical: {identical}"
    )
    print(
        f"forced replay: {forced_s:.3f} s, {result['forced_rtf']:.0f}x real time "
        f"(target >= {FORCED_TARGET:.0f}x: {ok(result['forced_rtf'] >= FORCED_TARGET)})"
    )
    print(
        f"view export:   {view_us:.1f} µs/tick vs rr.log per tick {rrlog_us:.0f} µs/tick: "
        f"{result['view_ratio']:.0f}x (target >= {VIEW_TARGET:.0f}x: "
        f"{ok(result['view_ratio'] >= VIEW_TARGET)})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
