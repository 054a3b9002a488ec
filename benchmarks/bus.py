"""Benchmark of the Dynamixel cycle on the bus emulator (a script, not a test).

Starts ``asterisk emulate`` in its own process (1 Mbps wire model) and drives it with the
Dynamixel backend at the 17.6 ms period: one SYNC_WRITE of 18 goals, 18 unicast reads and the
slow read of one servo per cycle. For return delay 0 and the factory 250 (500 µs) it prints the
measured active time per cycle against the computed wire time, the host overhead (the
difference), and the overruns of 17.6 ms; target: none at 1 Mbps over 10,000 cycles.

    python benchmarks/bus.py [--cycles 10000] [--default-cycles 1000] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from asterisk_logs.analysis.lift import lift_postures
from asterisk_logs.backend import CONTROL_PERIOD_NS
from asterisk_logs.dynamixel.backend import DynamixelBackend, DynamixelConfig
from asterisk_logs.geometry import default_model

BAUD = 1_000_000


def wire_time_s(return_delay: int, baud: int = BAUD) -> float:
    """Bytes on the wire in one cycle x 10 bits / baud, plus the servos' return delays."""
    sync_write = 4 + 2 + 18 * 3 + 1 + 1  # header, id, len, inst, addr, n, 18 x (id + 2), sum
    read = 8 + 8  # request (8) + status with 2 bytes (8)
    slow = 8 + 10  # request + status with 4 bytes
    n_bytes = sync_write + 18 * read + slow
    return n_bytes * 10 / baud + 19 * return_delay * 2e-6


def measure(return_delay: int, cycles: int) -> dict[str, Any]:
    """Run ``cycles`` cycles against a fresh emulator process."""
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(root)}
    cmd = [sys.executable, "-m", "asterisk_logs", "emulate", "--baud", str(BAUD)]
    cmd += ["--return-delay", str(return_delay)]
    emu = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env=env, start_new_session=True)
    try:
        assert emu.stdout is not None
        port = emu.stdout.readline().strip()
        model = default_model()
        config = DynamixelConfig(port, baud=BAUD, return_delay=return_delay, max_step_rad=10.0)
        backend = DynamixelBackend(config, model)
        q0 = lift_postures(model, 2).q[0]
        active = np.empty(cycles)
        for k in range(cycles):
            t0 = time.perf_counter()
            backend.write(q0)
            backend.read()
            active[k] = time.perf_counter() - t0
            backend.wait_period()
        overruns = int(np.sum(active > CONTROL_PERIOD_NS * 1e-9))
        backend.close()
    finally:
        emu.terminate()
        emu.wait(timeout=10)
    wire = wire_time_s(return_delay)
    return {
        "return_delay": return_delay,
        "cycles": cycles,
        "active_ms_median": float(np.median(active) * 1e3),
        "active_ms_p99": float(np.percentile(active, 99) * 1e3),
        "active_ms_max": float(active.max() * 1e3),
        "wire_ms": wire * 1e3,
        "host_overhead_ms_median": float((np.median(active) - wire) * 1e3),
        "overruns": overruns,
        "period_overruns_counted_by_backend": backend.overruns,
    }


def host_floor(cycles: int, return_delay: int = 0) -> dict[str, Any]:
    """The cycle's sleeps alone: 19 waits of wire time / 19, then the rest of the period."""
    wait = wire_time_s(return_delay) / 19
    period = CONTROL_PERIOD_NS * 1e-9
    active = np.empty(cycles)
    nxt = time.monotonic()
    for k in range(cycles):
        t0 = time.perf_counter()
        for _ in range(19):
            time.sleep(wait)
        active[k] = time.perf_counter() - t0
        nxt += period
        delay = nxt - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        else:
            nxt = time.monotonic()
    return {
        "cycles": cycles,
        "active_ms_median": float(np.median(active) * 1e3),
        "active_ms_max": float(active.max() * 1e3),
        "overruns": int(np.sum(active > period)),
        "cycles_woken_5ms_late": int(np.sum(active - 19 * wait > 0.005)),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=10_000)
    parser.add_argument("--default-cycles", type=int, default=1_000)
    parser.add_argument(
        "--floor-cycles", type=int, default=None, help="cycles of the host floor (--cycles)"
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    floor_n = args.cycles if args.floor_cycles is None else args.floor_cycles
    if min(args.cycles, args.default_cycles, floor_n) < 1:
        parser.error("give at least 1 cycle for each run")
    runs = [measure(0, args.cycles), measure(250, args.default_cycles)]
    floor = host_floor(floor_n)
    if args.json:
        print(json.dumps({"runs": runs, "host_floor": floor}, indent=2))
        return 0
    for r in runs:
        ok = "meets" if r["overruns"] == 0 else "misses"
        print(
            f"return delay {r['return_delay']:3d} (x 2 µs), {r['cycles']} cycles at 1 Mbps: "
            f"active {r['active_ms_median']:.2f} ms median, {r['active_ms_p99']:.2f} p99, "
            f"{r['active_ms_max']:.2f} max; wire {r['wire_ms']:.2f} ms; host overhead "
            f"{r['host_overhead_ms_median']:.2f} ms; overruns of 17.6 ms: {r['overruns']}"
            + (f" (target: none: {ok})" if r["return_delay"] == 0 else "")
        )
    print(
        f"host floor, {floor['cycles']} cycles of the same sleeps with no bus: active "
        f"{floor['active_ms_median']:.2f} ms median, {floor['active_ms_max']:.2f} max; "
        f"overruns of 17.6 ms: {floor['overruns']}; cycles whose sleeps ended > 5 ms late "
        f"in all: {floor['cycles_woken_5ms_late']}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
