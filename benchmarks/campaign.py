"""Benchmark of campaigns on Dask (a script, not a test).

Runs, in the same process run:

* ``--lifts`` paper-lifts (the proposed method at as many K1z) and ``--climbs`` short climbs
  (1 rung; both methods, 250 and 300 mm) one after another in this process, each through the
  task a campaign worker runs (record the RunSpec into a log, summarise it): the baseline a
  user has without a campaign, a shell loop;
* the same runs as one campaign on ``--workers`` local Dask workers (one thread each), cluster
  start included, and the workers' own task times;
* a catalogue of ``--rows`` rows written and read back with a query (pandas).

Prints the speed-up (one by one / campaign wall time; target >= 1.7x on 2 cores), the
scheduling overhead (campaign wall time x workers over the tasks' summed wall time, minus 1:
start-up, idle workers and Dask's own work; target <= 5 %) and the query time (target <=
0.2 s for 10,000 rows). Two simulations at once on a 2-core machine that other work shares do
not each run at full speed, so the speed-up measures the machine as much as the engine.

    python benchmarks/campaign.py [--lifts 8] [--climbs 4] [--workers 2] [--rows 10000] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np
import pandas as pd

from asterisk_logs.campaign import CampaignSpec, run_campaign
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


def one_by_one(campaign: CampaignSpec, folder: Path) -> float:
    """Every run of ``campaign`` in this process, one after another [s]."""
    runs = folder / "runs"
    runs.mkdir(parents=True)
    t0 = time.perf_counter()
    for job in expand(campaign):
        row = TASKS[job.kind](job.payload, job.run_id, str(runs))
        if row.get("status") != "done":
            raise SystemExit(f"error: run {job.run_id} failed: {row.get('error')}")
    return time.perf_counter() - t0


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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lifts", type=int, default=8)
    ap.add_argument("--climbs", type=int, default=4)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--rows", type=int, default=10_000)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    campaign = spec(args.lifts, args.climbs)
    with tempfile.TemporaryDirectory() as tmp:
        serial = one_by_one(campaign, Path(tmp) / "serial")
        t0 = time.perf_counter()
        result = run_campaign(campaign, Path(tmp) / "campaign", workers=args.workers)
        wall = time.perf_counter() - t0
        if result.failed:
            raise SystemExit(f"error: {result.failed} run(s) of the campaign failed")
        tasks = float(result.runs["wall_s"].sum())
        took = catalogue_query(args.rows, Path(tmp) / "catalogue")
    out = {
        "runs": len(result.runs),
        "workers": args.workers,
        "one_by_one_s": round(serial, 2),
        "campaign_s": round(wall, 2),
        "speedup": round(serial / wall, 2),
        "tasks_s": round(tasks, 2),
        "overhead": round(wall * args.workers / tasks - 1.0, 3),
        "query_rows": args.rows,
        "query_s": round(took, 4),
    }
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{out['runs']} runs: one by one {serial:.1f} s, campaign on {args.workers} workers ")
    print(f"  {wall:.1f} s (speed-up {out['speedup']:.2f}x, target >= 1.7x on 2 cores)")
    print(f"scheduling overhead {out['overhead'] * 100:.1f} % of the tasks' time (target <= 5 %)")
    print(f"catalogue of {args.rows} rows read and queried in {took:.3f} s (target <= 0.2 s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
