"""Benchmark of replay and views on a 10-minute log (a script, not a test).

Records 10 minutes of ``hold`` in simulation (34,091 ticks), then measures in the same run:

* free replay (the controller stepped tick after tick), as a real-time factor; target >= 500x;
* forced replay (vectorised one-step responses), as a real-time factor; target >= 10,000x;
* ``asterisk view`` export (decoding the frames, ``send_columns`` of every series and of the 3D
  robot, saving the .rrd) per tick, against logging per tick with ``rr.log`` (what a user would
  write otherwise; measured on ``--rrlog-ticks`` ticks). The baseline logs only the view's time
  series (Fig. 8-10, s_z, s_x, the measured joints), not the 3D entities, so the ratio is a lower
  bound; target >= 50x faster.

Each measurement runs in its own process (as a user runs each command), best of 3 repeats;
replay times exclude reading the log (reported separately).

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
from replay import modes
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


def _part(name: str, path: Path, rrlog_ticks: int, tmp: Path) -> dict[str, Any]:
    """One measurement (run in its own process by main, as a user runs each command)."""
    t0 = time.perf_counter()
    inputs = rp.load_inputs(path)
    out: dict[str, Any] = {"load_s": time.perf_counter() - t0, "ticks": len(inputs.q)}
    repeats = 3  # best of: the first run in a fresh process also pays page faults and warm-up
    if name == "free":
        best = float("inf")
        for _ in range(repeats):
            ctl = rp.build_controller(inputs, None, {})
            t0 = time.perf_counter()
            values = modes.free(inputs, ctl)[0]
            best = min(best, time.perf_counter() - t0)
        out["s"] = best
        out["identical"] = values.tobytes() == inputs.values.tobytes()
    elif name == "forced":
        best = float("inf")
        for _ in range(repeats):
            ctl = rp.build_controller(inputs, None, {})
            t0 = time.perf_counter()
            modes.forced(inputs, ctl)
            best = min(best, time.perf_counter() - t0)
        out["s"] = best
    elif name == "view":
        best = float("inf")
        for _ in range(repeats):
            log = open_log(path)  # reading the log is not part of either side of the comparison
            t0 = time.perf_counter()
            rec, bp = build_recording([path], [log])
            rec.save(tmp / "view.rrd", default_blueprint=bp)
            best = min(best, time.perf_counter() - t0)
        out["us_per_tick"] = best / len(inputs.q) * 1e6
    else:
        out["us_per_tick"] = _rr_log_per_tick(path, min(rrlog_ticks, len(inputs.q)), tmp / "b.rrd")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--rrlog-ticks", type=int, default=1000)
    parser.add_argument("--json", action="store_true")
    parser.add_argument(
        "--part", choices=("free", "forced", "view", "rrlog"), help=argparse.SUPPRESS
    )
    parser.add_argument("--log", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.part:
        print(json.dumps(_part(args.part, Path(args.log), args.rrlog_ticks, Path(args.log).parent)))
        return 0

    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(root)}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "ten.mcap"
        # Every step in its own process, as a user runs each command.
        cmd = [sys.executable, "-m", "asterisk_logs", "record", "--scenario", "hold"]
        cmd += ["--duration", str(args.minutes * 60), "--out", str(path), "--no-progress"]
        subprocess.run(cmd, check=True, capture_output=True, env=env)
        parts = {}
        for name in ("free", "forced", "view", "rrlog"):
            run = subprocess.run(
                [
                    sys.executable,
                    __file__,
                    "--part",
                    name,
                    "--log",
                    str(path),
                    "--rrlog-ticks",
                    str(args.rrlog_ticks),
                ],
                check=True,
                capture_output=True,
                text=True,
                env=env,
            )
            parts[name] = json.loads(run.stdout)
    ticks = parts["free"]["ticks"]
    log_s = ticks * CONTROL_PERIOD_NS * 1e-9
    load_s = parts["free"]["load_s"]
    free_s, forced_s = parts["free"]["s"], parts["forced"]["s"]
    identical = parts["free"]["identical"]
    view_us, rrlog_us = parts["view"]["us_per_tick"], parts["rrlog"]["us_per_tick"]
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
