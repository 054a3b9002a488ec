"""Benchmark of the simulation's speed (a script, not a test).

For the paper-lift scenario with the proposed controller, prints the real-time factor of:

* bare physics, fixed controls: the same MuJoCo model stepped the same number of times with the
  start posture held (what a user would get from MuJoCo alone; the robot stays still, so its
  contact solve is cheaper than during a lift);
* bare physics, replayed controls: the control loop's own goal positions replayed open loop
  (the same motion, bit for bit, without Python in the loop);
* control loop: ``asterisk_logs.loop.run`` with the controller in the loop (read, step, write
  every 17.6 ms, 8 physics steps in between), no observers;
* full ``asterisk sim``: the loop plus the fall detector, ground truth every tick and the summary.

and the ratios to bare physics. Targets: control loop >= 20x real time; control loop costs
<= 1.3x bare physics (of the same motion: the replayed controls; the ratio to fixed controls is
printed too). Best of ``--repeats``.

    python benchmarks/sim.py [--repeats 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import mujoco

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from asterisk_logs import default_model
from asterisk_logs.controllers import make_controller
from asterisk_logs.loop import run
from asterisk_logs.scenarios import make_scenario
from benchmarks._physics import bare_physics_s
from sim.backend import SimBackend
from sim.experiment import simulate
from sim.mjcf import Scene
from sim.servo import ServoModel

RTF_TARGET = 20.0
OVERHEAD_TARGET = 1.3


def _report(result: dict[str, Any], best: dict[str, float], repeats: int) -> None:
    sim_s, steps = result["sim_time_s"], result["physics_steps"]
    print(f"paper-lift, {sim_s:.2f} s simulated ({steps} physics steps), best of {repeats}:")
    labels = (
        ("bare", "bare physics, fixed controls"),
        ("replayed", "bare physics, replayed controls"),
        ("loop", "control loop"),
        ("full", "asterisk sim (loop + truth + summary)"),
    )
    for name, label in labels:
        print(f"  {label:38s} {result['rtf'][name]:7.1f}x real time   {best[name]:.3f} s")
    ok_rtf = "meets" if result["rtf"]["loop"] >= RTF_TARGET else "misses"
    ok_ovh = "meets" if result["loop_over_replayed"] <= OVERHEAD_TARGET else "misses"
    print(f"  control loop real-time factor: target >= {RTF_TARGET:.0f}x ({ok_rtf})")
    print(
        f"  control loop / bare physics of the same motion: {result['loop_over_replayed']:.2f}x "
        f"(target <= {OVERHEAD_TARGET}x: {ok_ovh})"
    )
    print(
        f"  control loop / fixed-control physics: {result['loop_over_bare']:.2f}x; "
        f"asterisk sim / same motion: {result['full_over_replayed']:.2f}x"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)

    model = default_model()
    scene = Scene(model, ServoModel(model.stall_torque_nm))
    scenario = make_scenario("paper-lift", make_controller("proposed", model), 0.3)
    sim_s = scenario.ticks * scenario.period_ns * 1e-9
    steps = scenario.ticks * scene.substeps

    def bare() -> float:
        b = SimBackend(scene)
        m, d = b.model, b.data
        t0 = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(m, d)
        return time.perf_counter() - t0

    goals: list[Any] = []

    def loop() -> float:
        b = SimBackend(scene)
        ctl = make_controller("proposed", model)
        t0 = time.perf_counter()
        outcome = run(b, ctl, scenario)
        elapsed = time.perf_counter() - t0
        assert outcome.ticks == scenario.ticks
        return elapsed

    def record_goals() -> None:
        b = SimBackend(scene)

        def keep(event: Any) -> None:
            goals.append(b.data.ctrl.copy())

        run(b, make_controller("proposed", model), scenario, [keep])

    def replayed() -> float:
        b = SimBackend(scene)
        return bare_physics_s(b, goals, scene.substeps)

    def full() -> float:
        ctl = make_controller("proposed", model)
        t0 = time.perf_counter()
        result = simulate(model, ctl, scenario, settle_s=0.0)
        assert not result.summary["fell"]
        return time.perf_counter() - t0

    record_goals()
    runs = (("bare", bare), ("replayed", replayed), ("loop", loop), ("full", full))
    best = {name: min(f() for _ in range(args.repeats)) for name, f in runs}
    result: dict[str, Any] = {
        "scenario": "paper-lift",
        "sim_time_s": sim_s,
        "physics_steps": steps,
        "rtf": {k: sim_s / v for k, v in best.items()},
        "loop_over_replayed": best["loop"] / best["replayed"],
        "loop_over_bare": best["loop"] / best["bare"],
        "full_over_replayed": best["full"] / best["replayed"],
        "targets": {"rtf_min": RTF_TARGET, "loop_over_replayed_max": OVERHEAD_TARGET},
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    _report(result, best, args.repeats)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
