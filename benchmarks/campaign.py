"""Benchmark of campaigns on Dask (a script, not a test).

Runs, in the same process run:

* ``--lifts`` paper-lifts (the proposed method at as many K1z) and ``--climbs`` short climbs
  (1 rung; both methods, 250 and 300 mm) one after another in this process, each through the
  task a campaign worker runs (record the RunSpec into a log, summarise it): the baseline a
  user has without a campaign, a plain loop in a process that has imported the package (its
  first run also imports the recorder, the simulator and MuJoCo, as a worker does);
* the same runs as one campaign on ``--workers`` local Dask workers (one thread each), the
  whole of :func:`run_campaign` timed: cluster start, spec expansion, each worker's imports,
  the runs, the catalogue writes and the cluster's close;
* a catalogue of ``--rows`` rows written and read back with a query (pandas).

Prints the speed-up (one by one / campaign wall time; target >= 1.7x on 2 cores) and the
campaign's overhead: the workers' time not spent in a task, over the tasks' time,
``(campaign wall x workers - sum of task walls) / sum of task walls``, split into the start
(call to a worker's first task: the cluster's and the worker processes' start), the close (last
task to return) and the scheduling overhead once the workers are up (target <= 5 %): the tail
(workers idle while the last tasks finish) and the gaps between tasks. It also prints
how much longer a task takes in the campaign than alone (two simulations at once on a
machine's cores do not each run at full speed), and so the speed-up the campaign would have
if scheduling cost nothing. The machine's load average is printed with each measurement:
other work on the machine slows the campaign's two workers more than the one-by-one loop.

    python benchmarks/campaign.py [--lifts 8] [--climbs 4] [--workers 2] [--rows 10000] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np
import pandas as pd

from asterisk_logs.campaign import CampaignSpec, Progress, run_campaign
from asterisk_logs.campaign.catalogue import query, read_catalogue, write_catalogue
from asterisk_logs.campaign.jobs import expand
from asterisk_logs.campaign.tasks import TASKS


def spec(lifts: int, climbs: int) -> CampaignSpec:
    """The benchmark's runs as one campaign spec."""
    runs: list[dict[str, Any]] = [
        {"scenario": "paper-lift", "controller": "proposed", "K1z": round(0.05 + 0.025 * k, 4)}
        for k in range(lifts)
    ]
    kinds = [(c, mm) for c in ("proposed", "previous") for mm in (250, 300)]
    runs += [
        {"scenario": "climb", "rungs": 1, "controller": c, "l": mm}
        for c, mm in (kinds * (climbs // len(kinds) + 1))[:climbs]
    ]
    return CampaignSpec.from_dict({"mode": "run", "runs": runs})


def one_by_one(campaign: CampaignSpec, folder: Path) -> list[float]:
    """Every run of ``campaign`` in this process, one after another: each one's time [s]."""
    runs = folder / "runs"
    runs.mkdir(parents=True)
    times = []
    for job in expand(campaign):
        t0 = time.perf_counter()
        row = TASKS[job.kind](job.payload, job.run_id, str(runs))
        times.append(time.perf_counter() - t0)
        if row.get("status") != "done":
            raise SystemExit(f"error: run {job.run_id} failed: {row.get('error')}")
    return times


class Clock(Progress):
    """When each run's row came back to this process [s, from ``t0``]."""

    def __init__(self, t0: float) -> None:
        self.t0 = t0
        self.started = 0.0
        self.arrivals: list[tuple[float, float]] = []  # (arrival, the task's own wall time)

    def start(self, total: int, skipped: int, dashboard: str | None) -> None:
        self.started = time.perf_counter() - self.t0

    def finished(self, row: dict[str, Any]) -> None:
        self.arrivals.append((time.perf_counter() - self.t0, float(row["wall_s"])))


def in_campaign(campaign: CampaignSpec, folder: Path, workers: int) -> dict[str, Any]:
    """The campaign's wall time and where the workers' time went [s]."""
    cpu0 = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    clock = Clock(t0)
    result = run_campaign(campaign, folder, workers=workers, progress=clock)
    wall = time.perf_counter() - t0
    cpu1 = resource.getrusage(resource.RUSAGE_SELF)
    if result.failed:
        raise SystemExit(f"error: {result.failed} run(s) of the campaign failed")
    arrivals = sorted(clock.arrivals)
    tasks = sum(w for _, w in arrivals)
    first_start = min(a - w for a, w in arrivals)
    last = arrivals[-1][0]
    # Each of the other workers idles from its last task's end to the campaign's last one.
    tail = sum(last - a for a, _ in arrivals[-workers:-1])
    idle = wall * workers - tasks
    return {
        "campaign_s": wall,
        "tasks_s": tasks,
        "ready_s": clock.started,
        "start_s": first_start,
        "close_s": wall - last,
        "tail_worker_s": tail,
        "gaps_worker_s": idle - workers * (first_start + wall - last) - tail,
        "main_cpu_s": (cpu1.ru_utime + cpu1.ru_stime) - (cpu0.ru_utime + cpu0.ru_stime),
        "task_times_s": [w for _, w in arrivals],
    }


def catalogue_query(rows: int, folder: Path) -> float:
    """Seconds to read a catalogue of ``rows`` rows and query it (written first)."""
    rng = np.random.default_rng(1)
    frame = pd.DataFrame(
        {
            "run_id": [f"{k:016x}" for k in range(rows)],
            "status": "done",
            "controller": rng.choice(["proposed", "previous"], rows),
            "K1z": rng.choice([0.05, 0.1, 0.2, 0.3], rows),
            "l": rng.choice(np.arange(245, 351, 5), rows),
            "peak_E_mm": rng.uniform(5, 40, rows),
            "rungs_climbed": rng.integers(0, 4, rows),
            "fell": rng.random(rows) < 0.1,
            "wall_s": rng.uniform(1, 60, rows),
        }
    )
    folder.mkdir(parents=True)
    write_catalogue(folder, frame.to_dict("records"))
    t0 = time.perf_counter()
    hit = query(read_catalogue(folder), "controller == 'previous' and l >= 320 and not fell")
    took = time.perf_counter() - t0
    if hit.empty:
        raise SystemExit("error: the query selected nothing")
    return took


def _load() -> float:
    return round(os.getloadavg()[0], 2)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lifts", type=int, default=8)
    ap.add_argument("--climbs", type=int, default=4)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--rows", type=int, default=10_000)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    campaign = spec(args.lifts, args.climbs)
    n = args.workers
    with tempfile.TemporaryDirectory() as tmp:
        load = {"load_before_one_by_one": _load()}
        alone = one_by_one(campaign, Path(tmp) / "serial")
        load["load_before_campaign"] = _load()
        c = in_campaign(campaign, Path(tmp) / "campaign", n)
        load["load_after"] = _load()
        took = catalogue_query(args.rows, Path(tmp) / "catalogue")
    serial, wall, tasks = sum(alone), c["campaign_s"], c["tasks_s"]
    out = {
        "runs": len(alone),
        "workers": n,
        "one_by_one_s": round(serial, 2),
        "one_by_one_first_s": round(alone[0], 2),
        "one_by_one_median_s": round(float(np.median(alone)), 2),
        "campaign_s": round(wall, 2),
        "speedup": round(serial / wall, 2),
        "tasks_s": round(tasks, 2),
        "task_median_s": round(float(np.median(c["task_times_s"])), 2),
        "slowdown": round(tasks / serial, 2),
        "speedup_without_overhead": round(n * serial / tasks, 2),
        "overhead": round((wall * n - tasks) / tasks, 3),
        "scheduling_overhead": round((c["tail_worker_s"] + c["gaps_worker_s"]) / tasks, 3),
        **{k: round(v, 2) for k, v in c.items() if k != "task_times_s"},
        "query_rows": args.rows,
        "query_s": round(took, 4),
        **load,
    }
    if args.json:
        print(json.dumps(out))
        return 0
    share = {k: c[k] / tasks * 100 for k in ("tail_worker_s", "gaps_worker_s")}
    print(f"{out['runs']} runs, load average {load['load_before_one_by_one']} before")
    print(
        f"one by one: {serial:.1f} s (first run {alone[0]:.2f} s, median "
        f"{out['one_by_one_median_s']:.2f} s); load {load['load_before_campaign']} after"
    )
    print(
        f"campaign on {n} workers: {wall:.1f} s, speed-up {out['speedup']:.2f}x "
        f"(target >= 1.7x on 2 cores); load {load['load_after']} after"
    )
    print(
        f"  a task took {out['slowdown']:.2f}x its time alone (median "
        f"{out['task_median_s']:.2f} s): with no overhead the speed-up would be "
        f"{out['speedup_without_overhead']:.2f}x"
    )
    print(f"campaign overhead {out['overhead'] * 100:.1f} % of the tasks' time:")
    print(
        f"  start {c['start_s']:.2f} s before a worker's first task "
        f"({n * c['start_s'] / tasks:.0%}; cluster up, workers warm at {c['ready_s']:.2f} s), "
        f"close {c['close_s']:.2f} s ({n * c['close_s'] / tasks:.0%})"
    )
    print(
        f"  scheduling once the workers are up {out['scheduling_overhead'] * 100:.1f} % "
        f"(target <= 5 %): tail {c['tail_worker_s']:.2f} worker-s "
        f"({share['tail_worker_s']:.0f} %), gaps {c['gaps_worker_s']:.2f} worker-s "
        f"({share['gaps_worker_s']:.0f} %); this process used {c['main_cpu_s']:.1f} s of CPU "
        "(scheduler, catalogue)"
    )
    print(f"catalogue of {args.rows} rows read and queried in {took:.3f} s (target <= 0.2 s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
