"""Benchmark of the controllers' per-tick cost (a script, not a test).

Prints, for each controller (proposed, previous), the µs per ``step()`` on realistic inputs (the
lift start posture, closed loop: measured = last command + σ = 0.002 rad noise, d_move = 0 for
200 steps then ±0.0005 m in 150 mm strokes), best of
9 repeats, and its ratio to the 35 µs target, and the proposed method through its numpy step
methods (the reference the float path transcribes); then the µs per tick of the same per-leg work
evaluated vectorised over 34,000 ticks with the public Kinematics methods and the proposed
controller's elementwise support_flags/force_margin, and the ratio step-loop / vectorised
(target >= 20x).

    python benchmarks/controller.py [--steps 5000] [--ticks 34000] [--repeats 9] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from asterisk_logs import default_model
from asterisk_logs.analysis.lift import lift_postures
from asterisk_logs.controllers import (
    ForceDistributionController,
    ThreeLegController,
)
from asterisk_logs.kinematics import FloatArray, kinematics

STEP_TARGET_US = 35.0
VECTOR_RATIO_TARGET = 20.0
NOISE_RAD = 0.002


def _inputs(steps: int, seed: int) -> tuple[FloatArray, list[float]]:
    q0 = lift_postures(default_model(), 2).q[0]
    rng = np.random.default_rng(seed)
    qs = q0 + rng.normal(0.0, NOISE_RAD, (steps, 6, 3))
    # 200 samples still, then the body rises and sinks by 150 mm in turn (stays in reach).
    moves = [
        0.0 if i < 200 else (-0.0005 if ((i - 200) // 300) % 2 == 0 else 0.0005)
        for i in range(steps)
    ]
    return qs, moves


def step_us(cls: Any, steps: int, repeats: int, fused: bool = True) -> float:
    """Best-of-``repeats`` µs per step of a fresh controller over ``steps`` ticks.

    ``fused=False`` runs the overridable numpy step methods instead of the float transcription
    (what a user writing the controller with numpy would get).
    """
    model = default_model()
    qs, moves = _inputs(steps, seed=0)
    rows = list(qs)
    noise_rows = list(qs - qs[0])
    best = float("inf")
    for _ in range(repeats):
        controller = cls(model)
        controller.fused = fused
        step = controller.step
        # Closed loop with an ideal servo plus encoder noise: measured = last command + noise.
        q_cmd = rows[0]
        controller.reset(q_cmd)
        t0 = time.perf_counter()
        for noise, d in zip(noise_rows, moves, strict=True):
            q_cmd = step(q_cmd + noise, d)
        best = min(best, time.perf_counter() - t0)
    return best / steps * 1e6


def vectorised_us(ticks: int, repeats: int) -> float:
    """Best-of-``repeats`` µs per tick of the step's per-leg work on (ticks, 6, 3) arrays."""
    model = default_model()
    k = kinematics(model)
    controller = ForceDistributionController(model)
    qs, _ = _inputs(ticks, seed=1)
    p_d = k.forward(lift_postures(model, 2).q[0])
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        p, s_d = k.feet_and_supporting(qs)  # FK and supporting directions
        e = p - p_d  # foot position errors
        s_x, s_z = controller.support_flags(s_d)
        f_m = controller.force_margin(s_z, e[..., 0])  # eq. (5)
        sol = k.inverse(p_d + 0.5 * e, qs[..., 0])  # IK, J1 branch from the measured q1
        best = min(best, time.perf_counter() - t0)
        assert sol.q.shape == qs.shape and f_m.shape == s_x.shape == (ticks, 6)
    return best / ticks * 1e6


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--ticks", type=int, default=34000)
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)

    result: dict[str, Any] = {"steps": args.steps, "ticks": args.ticks, "repeats": args.repeats}
    for cls in (ForceDistributionController, ThreeLegController):
        us = step_us(cls, args.steps, args.repeats)
        result[f"{cls.name}_step_us"] = us
        result[f"{cls.name}_step_vs_target"] = us / STEP_TARGET_US
    numpy_us = step_us(ForceDistributionController, args.steps, args.repeats, fused=False)
    result["proposed_numpy_step_us"] = numpy_us
    result["numpy_over_fused"] = numpy_us / result["proposed_step_us"]
    vec = vectorised_us(args.ticks, args.repeats)
    result["vectorised_tick_us"] = vec
    result["step_over_vectorised"] = result["proposed_step_us"] / vec
    result["targets"] = {"step_us_max": STEP_TARGET_US, "ratio_min": VECTOR_RATIO_TARGET}

    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"step loop, {args.steps} steps, best of {args.repeats}:")
    for name in ("proposed", "previous"):
        us = result[f"{name}_step_us"]
        ok = "meets" if us <= STEP_TARGET_US else "misses"
        print(
            f"  {name:9s} {us:8.1f} µs/step   {us / STEP_TARGET_US:5.2f}x the "
            f"{STEP_TARGET_US:.0f} µs target ({ok})"
        )
    print(
        f"  proposed with its numpy step methods {numpy_us:.1f} µs/step: the float path is "
        f"{result['numpy_over_fused']:.2f}x faster"
    )
    ratio = result["step_over_vectorised"]
    ok = "meets" if ratio >= VECTOR_RATIO_TARGET else "misses"
    print(f"vectorised per-leg math, {args.ticks} ticks: {vec:8.3f} µs/tick")
    print(
        f"  step loop / vectorised (proposed): {ratio:6.1f}x   "
        f"(target >= {VECTOR_RATIO_TARGET:.0f}x: {ok})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
