"""How robust the climb is: pass rates over ladders, servo laws and perturbations (a script).

Runs ``climb --rungs 3`` for every rung spacing from 245 to 350 mm in 5 mm steps, with both
controllers and both servo laws (ideal, realistic): the nominal grid, 88 climbs. Then, per
controller, ``--seeds`` perturbed climbs at 300 mm (``asterisk sim climb --seed N``: the
ladder, the robot's mass, the servos' compliance and the start posture drawn from the
distributions of :mod:`sim.perturb`; realistic servos, whose encoders quantise the readings).
The climbs run in parallel over the machine's cores (``--workers``).

A climb passes the criteria of docs/gait.md: not fallen, the gait done after 3 lifts, the body
risen 3 l (within 20 mm), every hook seated in its U on the right rung at every lift's start
(simulator truth), no servo at stall for more than 5 % of the climb. Prints the pass rate per
row and each failure with its reason (and seed); targets: 100 % of the nominal grid, >= 95 %
of the perturbed climbs. Run it under two BLAS kernels to see that outcomes agree:

    python benchmarks/robustness.py [--workers N] [--seeds 20] [--json]
    OPENBLAS_CORETYPE=Sandybridge python benchmarks/robustness.py --out sandy.json
    python benchmarks/robustness.py --compare haswell.json sandy.json [--markdown]

``--compare`` also takes two campaign folders (``asterisk sweep campaigns/robustness.toml
--out DIR``, one per kernel), judged from their catalogues by the same criteria.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from asterisk_logs.campaign.catalogue import read_catalogue
from asterisk_logs.campaign.criteria import (
    NOMINAL_TARGET,
    PERTURBED_TARGET,
    catalogue_climbs,
    climb_miss,
)
from asterisk_logs.errors import AsteriskError

RUNGS = 3
SPACINGS_MM = tuple(range(245, 351, 5))
#: The previous method climbs with eq. (11) as the text reads it: with the printed term (the
#: controller "previous") leg 3 carries the robot alone at stall through phases 1-2
#: (docs/gait.md, "The previous method in the gait").
CONTROLLERS = ("proposed", "previous-text")
SERVOS = ("ideal", "realistic")
SEED_SPACING_MM = 300


def climb(job: tuple[str, float, bool, int | None]) -> dict[str, Any]:
    """One climb and its verdict against the criteria."""
    from asterisk_logs import default_model  # noqa: PLC0415 (in the worker process)
    from asterisk_logs.controllers import make_controller  # noqa: PLC0415
    from asterisk_logs.scenarios import prepare  # noqa: PLC0415
    from sim.experiment import simulate  # noqa: PLC0415

    controller, spacing_mm, realistic, seed = job
    spacing = spacing_mm / 1000.0
    model = default_model().with_ladder(rung_spacing_m=spacing)
    ctl = make_controller(controller, model)
    scenario, runner = prepare("climb", ctl, spacing, rungs=RUNGS)
    t0 = time.perf_counter()
    s = simulate(model, runner, scenario, realistic=realistic, seed=seed).summary
    wall = time.perf_counter() - t0
    return {
        "controller": controller,
        "l_mm": spacing_mm,
        "servo": "realistic" if realistic else "ideal",
        "seed": seed,
        "reason": verdict(s, spacing),
        "rungs": s.get("rungs_climbed"),
        "rise_m": round(float(s.get("rise_m", 0.0)), 4),
        "saturated": s.get("saturated_servo_max_fraction"),
        "gait_stop": s.get("gait_stop"),
        "rtf": s.get("rtf"),
        "wall_s": round(wall, 1),
    }


def verdict(s: dict[str, Any], spacing: float) -> str | None:
    """None if the climb meets every criterion of docs/gait.md, else the first it misses
    (:func:`asterisk_logs.campaign.criteria.climb_miss`, as the campaign's tables judge)."""
    miss = climb_miss(s, spacing, RUNGS)
    return None if miss is None else miss.detail


def jobs(
    seeds: int,
    spacings: Iterable[int],
    controllers: Iterable[str] = CONTROLLERS,
    servos: Iterable[str] = SERVOS,
) -> list[tuple[str, float, bool, int | None]]:
    """The nominal grid, then the perturbed climbs (realistic servos, 300 mm)."""
    controllers, servos = list(controllers), list(servos)
    out: list[tuple[str, float, bool, int | None]] = [
        (c, float(mm), servo == "realistic", None)
        for c in controllers
        for servo in servos
        for mm in spacings
    ]
    out += [(c, float(SEED_SPACING_MM), True, n) for c in controllers for n in range(1, seeds + 1)]
    return out


def rows(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Pass rate per (controller, servo) of the nominal grid and per controller perturbed."""
    out = []
    for c in CONTROLLERS:
        for servo in SERVOS:
            group = [r for r in results if r["controller"] == c and r["servo"] == servo]
            group = [r for r in group if r["seed"] is None]
            out.append(_row(f"{c}, {servo}, every 5 mm", group, NOMINAL_TARGET))
        seeded = [r for r in results if r["controller"] == c and r["seed"] is not None]
        out.append(_row(f"{c}, realistic, {SEED_SPACING_MM} mm, seeds", seeded, PERTURBED_TARGET))
    return [r for r in out if r["runs"]]


def _row(name: str, group: list[dict[str, Any]], target: float) -> dict[str, Any]:
    passed = sum(r["reason"] is None for r in group)
    rate = passed / len(group) if group else 0.0
    return {"row": name, "runs": len(group), "passed": passed, "rate": rate, "target": target}


def report(results: list[dict[str, Any]], wall_s: float) -> str:
    """The text table of pass rates and the failures."""
    lines = [f"{'row':<42} {'passed':>9} {'rate':>7} {'target':>7}"]
    for r in rows(results):
        ok = "" if r["rate"] >= r["target"] else "  BELOW TARGET"
        lines.append(
            f"{r['row']:<42} {r['passed']:>4}/{r['runs']:<4} {r['rate'] * 100:>6.1f}% "
            f"{r['target'] * 100:>6.0f}%{ok}"
        )
    fails = [r for r in results if r["reason"] is not None]
    if fails:
        lines.append("\nfailures:")
    for r in sorted(fails, key=lambda r: (r["controller"], r["servo"], r["l_mm"], r["seed"] or 0)):
        seed = f" seed {r['seed']}" if r["seed"] is not None else ""
        lines.append(f"  {r['controller']} {r['servo']} {r['l_mm']:.0f} mm{seed}: {r['reason']}")
    rtfs = [r["rtf"] for r in results if r["rtf"]]
    if rtfs:
        lines.append(
            f"\nslowest climb: {min(rtfs)}x real time; {len(results)} climbs in "
            f"{wall_s:.0f} s (BLAS kernel: {os.environ.get('OPENBLAS_CORETYPE', 'default')})"
        )
    return "\n".join(lines)


def markdown(runs: dict[str, list[dict[str, Any]]]) -> str:
    """The pass-rate table of one or more runs (one column per BLAS kernel), for the docs."""
    names = list(runs)
    head = "| climbs | " + " | ".join(f"passed ({n})" for n in names) + " | target |"
    lines = [head, "|---" * (len(names) + 2) + "|"]
    per = {n: {r["row"]: r for r in rows(results)} for n, results in runs.items()}
    for row in per[names[0]]:
        cells = []
        for n in names:
            r = per[n].get(row)
            cells.append(f"{r['passed']}/{r['runs']} ({r['rate'] * 100:.0f} %)" if r else "-")
        target = per[names[0]][row]["target"] * 100
        lines.append(f"| {row} | " + " | ".join(cells) + f" | {target:.0f} % |")
    return "\n".join(lines)


def load_run(path: Path) -> dict[str, Any]:
    """A run to compare: an ``--out`` JSON file, or a campaign folder's climbs and kernel."""
    if not path.is_dir():
        run: dict[str, Any] = json.loads(path.read_text())
        return run
    frame = read_catalogue(path)  # a folder without a catalogue: CampaignError
    env_file = path / "environment.json"
    env = json.loads(env_file.read_text()) if env_file.is_file() else {}
    climbs = [
        {
            "controller": row["controller"],
            "servo": row["servo"],
            "l_mm": float(row["l_mm"]),
            "seed": None if row.get("seed") is None else int(row["seed"]),
            "reason": None if row["miss"] is None else row["miss"].detail,
            "rtf": row.get("rtf"),
        }
        for row in catalogue_climbs(frame)
    ]
    return {"kernel": env.get("OPENBLAS_CORETYPE") or "default", "climbs": climbs}


def compare(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> list[str]:
    """Climbs whose verdict differs between two runs of the benchmark."""

    def key(r: dict[str, Any]) -> tuple[Any, ...]:
        return (r["controller"], r["servo"], r["l_mm"], r["seed"])

    other = {key(r): r for r in b}
    out = []
    for r in a:
        s = other.get(key(r))
        if s is not None and (r["reason"] is None) != (s["reason"] is None):
            out.append(f"{key(r)}: {r['reason'] or 'pass'} vs {s['reason'] or 'pass'}")
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--seeds", type=int, default=20, help="perturbed climbs per controller")
    p.add_argument("--spacings", type=int, nargs="*", default=list(SPACINGS_MM), metavar="MM")
    p.add_argument("--controllers", nargs="+", default=list(CONTROLLERS), choices=CONTROLLERS)
    p.add_argument("--servos", nargs="+", default=list(SERVOS), choices=SERVOS)
    p.add_argument("--out", type=Path, help="write every climb's result as JSON")
    p.add_argument(
        "--compare", type=Path, nargs=2, metavar="RUN", help="compare two --out or campaign folders"
    )
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    p.add_argument(
        "--markdown", action="store_true", help="with --compare: print the docs' table of both"
    )
    args = p.parse_args()
    if args.compare:
        try:
            runs = [load_run(f) for f in args.compare]
        except AsteriskError as err:
            print(f"error: --compare: {err}", file=sys.stderr)
            return 2
        except (OSError, ValueError, KeyError) as err:
            hint = "give two --out files of this benchmark or two campaign folders"
            print(f"error: --compare: {err!r}; {hint}", file=sys.stderr)
            return 2
        if args.markdown:
            kernels = [r["kernel"] for r in runs]
            names = kernels if len(set(kernels)) == len(kernels) else [f.stem for f in args.compare]
            print(markdown({n: r["climbs"] for n, r in zip(names, runs, strict=True)}))
            return 0
        a, b = (r["climbs"] for r in runs)
        diff = compare(a, b)
        print("\n".join(diff) if diff else f"the {len(a)} verdicts agree")
        return 1 if diff else 0
    todo = jobs(args.seeds, args.spacings, args.controllers, args.servos)
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        results = list(pool.map(climb, todo))
    wall = time.perf_counter() - t0
    if args.out:
        kernel = os.environ.get("OPENBLAS_CORETYPE", "default")
        args.out.write_text(json.dumps({"kernel": kernel, "climbs": results}, indent=1))
    if args.json:
        rtfs = [r["rtf"] for r in results if r["rtf"]]
        print(json.dumps({"rows": rows(results), "slowest_rtf": min(rtfs) if rtfs else None}))
    else:
        print(report(results, wall))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
