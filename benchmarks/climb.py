"""Benchmark of a 3-rung climb in simulation (a script, not a test).

For ``climb --rungs 3`` with the proposed and the previous method (l = 300 mm), prints the
real-time factor of:

* bare physics, replayed controls: the climb's own goal positions replayed open loop into the
  same MuJoCo model (the same motion without Python in the loop: what MuJoCo alone costs);
* control loop: ``asterisk_logs.loop.run`` with the gait and the controller in the loop;
* full ``asterisk sim climb``: the loop plus the fall detector, ground truth and the summary;

and the ratios to bare physics (the price of the gait, which locates the ladder from the hooks
every tick, and of the controller). The settle before the run (the robot hanging still, 1 s)
is left out of the loop's and the physics' timings. Target: control loop >= 20x real time (as
the lift's). Best of ``--repeats``.

    python benchmarks/climb.py [--rungs 3] [--repeats 2] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from asterisk_logs import default_model
from asterisk_logs.controllers import make_controller
from asterisk_logs.loop import run
from asterisk_logs.scenarios import prepare
from benchmarks._physics import bare_physics_s
from sim.backend import SimBackend
from sim.experiment import SETTLE_S, simulate
from sim.mjcf import scene_for
from sim.servo import ServoModel

RTF_TARGET = 20.0


def measure(controller: str, rungs: int, repeats: int) -> dict[str, Any]:
    """Timings of the three ways for one controller."""
    model = default_model()
    scene = scene_for(model, ServoModel(model.stall_torque_nm), rungs)

    def make() -> tuple[Any, Any]:
        return prepare("climb", make_controller(controller, model), 0.3, rungs=rungs)

    goals: list[Any] = []

    def loop(keep: bool = False) -> tuple[float, int]:
        b = SimBackend(scene)
        b.settle(SETTLE_S)
        scenario, runner = make()

        def record(event: Any) -> None:
            goals.append(b.data.ctrl.copy())

        t0 = time.perf_counter()
        outcome = run(b, runner, scenario, [record] if keep else [])
        elapsed = time.perf_counter() - t0
        assert outcome.stop_reason is None, outcome.stop_reason
        return elapsed, outcome.ticks

    def replayed() -> float:
        b = SimBackend(scene)
        b.settle(SETTLE_S)
        return bare_physics_s(b, goals, scene.substeps)

    def full() -> float:
        scenario, runner = make()
        t0 = time.perf_counter()
        result = simulate(model, runner, scenario)
        assert result.summary["rungs_climbed"] == rungs
        return time.perf_counter() - t0  # includes the 1 s settle and the summary

    _, ticks = loop(keep=True)
    sim_s = ticks * 0.0176
    best = {
        "replayed": min(replayed() for _ in range(repeats)),
        "loop": min(loop()[0] for _ in range(repeats)),
        "full": min(full() for _ in range(repeats)),
    }
    return {
        "controller": controller,
        "rungs": rungs,
        "sim_time_s": sim_s,
        "rtf": {k: sim_s / v for k, v in best.items()},
        "loop_over_replayed": best["loop"] / best["replayed"],
        "full_over_replayed": best["full"] / best["replayed"],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rungs", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    results = [measure(c, args.rungs, args.repeats) for c in ("proposed", "previous")]
    if args.json:  # the proposed method's figures, the previous method's beside them
        print(json.dumps({**results[0], "previous": results[1]}, indent=2))
        return 0
    for r in results:
        ok_rtf = "meets" if r["rtf"]["loop"] >= RTF_TARGET else "misses"
        print(
            f"climb {r['rungs']} rungs with {r['controller']}: {r['sim_time_s']:.1f} s simulated; "
            f"real-time factor: bare physics (same motion) {r['rtf']['replayed']:.1f}x, control "
            f"loop {r['rtf']['loop']:.1f}x (target >= {RTF_TARGET:.0f}x: {ok_rtf}), asterisk sim "
            f"{r['rtf']['full']:.1f}x; control loop / bare physics {r['loop_over_replayed']:.2f}x, "
            f"asterisk sim / bare {r['full_over_replayed']:.2f}x"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
