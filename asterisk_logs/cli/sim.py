"""``asterisk sim``: run a scenario on the MuJoCo model of ASTERISK and print a summary."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from asterisk_logs.cli.common import (
    add_experiment_options,
    add_geometry_option,
    add_set_option,
    add_sim_option,
    print_json,
    run_exit,
    spec_from_args,
    table,
    verb_parser,
)
from asterisk_logs.cli.progress import Progress, wanted
from asterisk_logs.scenarios import SCENARIOS

__all__ = ["register"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``sim`` verb."""
    p = verb_parser(
        sub,
        "sim",
        "simulate a scenario (hold, paper-lift, climb) with a controller and summarise it; "
        "writes nothing (asterisk record writes a log)",
        "asterisk sim paper-lift --controller proposed --set K1z=0.2 --json\n"
        "  asterisk sim climb --rungs 3 --controller previous --json",
    )
    p.add_argument("scenario", choices=SCENARIOS, help="what the robot does")
    p.add_argument(
        "--controller",
        default="proposed",
        help="proposed (default), previous, package.module:Class or path/file.py:Class",
    )
    add_set_option(p)
    add_sim_option(p)
    p.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="length [s] (hold: 5; paper-lift, climb: all of it)",
    )
    add_experiment_options(p)
    p.add_argument(
        "--realistic",
        action="store_true",
        help="servo dead band, 0.29 deg encoder counts and gear friction",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (stderr)")
    add_geometry_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk sim``."""
    from recorder.backends import sim_settings  # noqa: PLC0415
    from sim.experiment import simulate  # noqa: PLC0415 (MuJoCo loads only for this verb)

    spec = spec_from_args(args)  # --sim names checked here, their values by sim_settings
    compliance, hook = sim_settings(spec)
    run = spec.build()
    progress = None
    if wanted(args.no_progress):
        progress = Progress.for_scenario(
            f"simulating {args.scenario}", run.scenario, run.controller
        )
    try:
        result = simulate(
            run.model,
            run.controller,
            run.scenario,
            realistic=spec.servo == "realistic",
            seed=spec.seed,
            observers=() if progress is None else (progress,),
            compliance=compliance,
            hook=hook,
        )
    finally:
        if progress is not None:
            progress.close()
    summary = result.summary
    if args.json:
        print_json(summary)
    else:
        print(_text(summary))
    note, code = run_exit(summary, args.duration)
    if note is not None:
        print(note, file=sys.stderr)
    return code


def _text(s: dict[str, Any]) -> str:
    head = (
        f"{s['scenario']} with {s['controller']} ({s['servo']} servos): "
        + (f"FELL at {s['fell_at_s']:.2f} s ({s['stop_reason']})" if s["fell"] else "held")
        + f", rose {s['rise_m'] * 1e3:.1f} mm of {s['commanded_rise_m'] * 1e3 + 0.0:.1f} mm "
        "commanded"
    )
    rows = [
        [
            f"leg {i}",
            s["peak_E_mm"][i],
            s["peak_ez_mm"][i],
            None if s["hooks_end"][i] < 0 else s["hooks_end"][i],
        ]
        for i in range(6)
    ]
    legs = table(["", "peak E [mm]", "peak |e_z| [mm]", "rung touched at end"], rows)
    legs += (
        "\n(rung touched at end: the rung each hook touches when the run ends, simulator "
        "truth, counted from the ladder's bottom rung = 0; — = touching none)"
    )
    tail = (
        f"s_z > 0 at the lift start: legs {s['sz_active_start']}; at its end: "
        f"legs {s['sz_active_end']}\n"
        f"peak servo torque {s['peak_torque_Nm']:.2f} N·m, saturated "
        f"{s['saturated_fraction'] * 100:.1f} % of ticks; "
        f"{s['sim_time_s']:.1f} s simulated in {s['wall_s']:.2f} s ({s['rtf']}x real time)"
    )
    if s.get("perturbation"):
        w = s["perturbation"]
        tail += (
            f"\nperturbed world, seed {w['seed']}: ladder yaw "
            f"{math.degrees(w['ladder_yaw_rad']):+.2f} deg, pitch "
            f"{math.degrees(w['ladder_pitch_rad']):+.2f} deg, mass x{w['mass_scale']:.3f} "
            "(every value: --json)"
        )
    if "rungs_climbed" in s:
        right = {
            True: "every hook seated on its rung at each lift's start after the legs moved",
            False: "a hook off its rung or beside it at a lift's start after the legs moved",
            None: "no lift started after the legs moved, so no hook check",
        }
        tail += (
            f"\nclimbed {s['rungs_climbed']} rung(s) (gait: {s['gait_stop'] or 'stopped'}); "
            f"{right[s['hooks_seated_right']]} (simulator truth); "
            f"most saturated servo {s['saturated_servo_max_fraction'] * 100:.1f} % of ticks"
        )
    return f"{head}\n{legs}\n{tail}"
