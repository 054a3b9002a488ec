"""``asterisk record``: run an experiment and write its MCAP log."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from asterisk_logs.cli.common import (
    add_experiment_options,
    add_geometry_option,
    add_set_option,
    check_output,
    experiment_from_args,
    model_from_args,
    perturbation_from_args,
    print_json,
    run_exit,
    verb_parser,
)
from asterisk_logs.cli.progress import Progress, wanted
from asterisk_logs.errors import ParameterError
from asterisk_logs.loop import TickEvent
from asterisk_logs.scenarios import SCENARIOS

if TYPE_CHECKING:
    from collections.abc import Callable

    from asterisk_logs.controllers.base import Controller
    from asterisk_logs.geometry import RobotModel
    from asterisk_logs.scenarios import Scenario
    from recorder.record import RecordResult
    from sim.perturb import Perturbation

__all__ = ["register"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``record`` verb."""
    p = verb_parser(
        sub,
        "record",
        "run a scenario and record every channel to an MCAP log",
        "asterisk record --scenario paper-lift --controller proposed --out run.mcap\n"
        "  asterisk record --scenario climb --rungs 3 --out climb.mcap",
    )
    p.add_argument(
        "--backend", choices=("sim", "dynamixel"), default="sim", help="robot (default: sim)"
    )
    p.add_argument("--port", help="serial port of the Dynamixel bus (or an emulator's pty)")
    p.add_argument("--baud", type=int, help="bus baud rate (dynamixel; default 1,000,000)")
    p.add_argument(
        "--bus-config", metavar="FILE.toml", help="Dynamixel config: ids, signs, zeros, compliance"
    )
    p.add_argument(
        "--scenario",
        choices=SCENARIOS,
        help="what the robot does (default paper-lift, said on stderr: it moves the robot)",
    )
    p.add_argument("--controller", default="proposed", help="proposed, previous or module:Class")
    add_set_option(p)
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")
    add_experiment_options(p)
    p.add_argument("--realistic", action="store_true", help="realistic servo model (sim)")
    p.add_argument(
        "--torque-off",
        action="store_true",
        help="dynamixel: limp, nothing sent; logs the joints while a person moves the legs",
    )
    p.add_argument(
        "--flush-interval",
        type=float,
        default=0.5,
        metavar="S",
        help="longest time between flushes to disk: what a crash can lose at most (default 0.5 s)",
    )
    p.add_argument(
        "--out",
        required=True,
        metavar="FILE.mcap",
        help="log file to write (refuses an existing file)",
    )
    p.add_argument("--force", action="store_true", help="let --out and --view-save overwrite")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--view",
        action="store_true",
        help="stream the views live to a Rerun viewer (spawned, serving on 127.0.0.1)",
    )
    p.add_argument(
        "--view-save",
        metavar="FILE.rrd",
        help="stream the live views to a file (refuses an existing file)",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    add_geometry_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk record``."""
    out = Path(args.out)
    _check_args(args, out)
    model, scenario, controller, _ = experiment_from_args(args, model_from_args(args))
    world = perturbation_from_args(args, scenario.rungs)
    progress = None
    if wanted(args.no_progress):
        progress = Progress.for_scenario(f"recording {out.name}", scenario, controller)

    live = None
    if args.view or args.view_save:
        import rerun as rr  # noqa: PLC0415

        from asterisk_logs.cli.view import stream_to_viewer  # noqa: PLC0415
        from replay.live import LiveView  # noqa: PLC0415

        rec = rr.RecordingStream("asterisk-logs")
        if args.view_save:
            rec.save(args.view_save)
        else:
            stream_to_viewer(rec)  # the viewer serves on loopback only
        live = LiveView(rec, model, run=out.stem)
    observers = [o for o in (progress, live) if o is not None]

    def observe(event: TickEvent) -> None:
        for o in observers:
            o(event)

    result = _record(args, model, controller, scenario, out, observe if observers else None, world)
    if live is not None:
        live.flush()
        live.rec.flush()
    if progress is not None:
        progress.close()
    summary = {"out": str(result.path), **result.summary}
    if args.json:
        print_json(summary)
    else:
        reason = result.outcome.stop_reason or "finished"
        rise = result.summary.get("rise_m")
        rose = f", body rose {rise * 1e3:.1f} mm" if rise is not None else ""
        print(
            f"wrote {result.path}: {result.outcome.ticks} ticks, {result.messages} messages "
            f"({reason}{rose})"
        )
    note, code = run_exit(result.summary, args.duration)
    if note is not None:
        print(note, file=sys.stderr)
    return code


#: Options that only one backend takes: option -> (attribute, backend).
_BACKEND_ONLY = {
    "--port": ("port", "dynamixel"),
    "--baud": ("baud", "dynamixel"),
    "--bus-config": ("bus_config", "dynamixel"),
    "--realistic": ("realistic", "sim"),
    "--torque-off": ("torque_off", "dynamixel"),
}


def _check_args(args: argparse.Namespace, out: Path) -> None:
    """Refuse every bad or ignored argument before any work."""
    check_output(out, args.force, "--out")
    if args.view_save:
        if Path(args.view_save).resolve() == out.resolve():
            raise ParameterError("--view-save is the --out log", "give another FILE.rrd")
        check_output(Path(args.view_save), args.force, "--view-save", ".rrd")
    if args.view and args.view_save:
        raise ParameterError("--view and --view-save together", "give one of them")
    for option, (attr, backend) in _BACKEND_ONLY.items():
        if getattr(args, attr) not in (None, False) and args.backend != backend:
            raise ParameterError(
                f"{option} with --backend {args.backend}",
                f"{option} is for --backend {backend}: drop it, or add --backend {backend}",
            )
    if args.baud is not None:
        from asterisk_logs.dynamixel.table import baud_register  # noqa: PLC0415

        baud_register(args.baud)
    if not (math.isfinite(args.flush_interval) and args.flush_interval > 0):
        raise ParameterError(
            f"--flush-interval {args.flush_interval}", "give a positive number of seconds"
        )
    if args.scenario is None:
        args.scenario = "paper-lift"
        print(
            "note: no --scenario given: recording paper-lift (the paper's lift, IV-D)",
            file=sys.stderr,
        )


def _record(  # noqa: PLR0917 (internal)
    args: argparse.Namespace,
    model: RobotModel,
    controller: Controller,
    scenario: Scenario,
    out: Path,
    progress: Callable[[TickEvent], None] | None,
    world: Perturbation | None = None,
) -> RecordResult:
    """Record on the backend the arguments name."""
    from recorder.record import record_sim  # noqa: PLC0415

    if args.backend == "dynamixel":
        import dataclasses  # noqa: PLC0415

        from asterisk_logs.dynamixel.backend import DynamixelConfig, load_config  # noqa: PLC0415
        from recorder.hardware import record_dynamixel  # noqa: PLC0415

        if args.bus_config:
            config = load_config(args.bus_config, port=args.port)
        elif args.port:
            config = DynamixelConfig(args.port)
        else:
            raise ParameterError("--backend dynamixel needs --port", "give the bus's serial port")
        if args.baud:
            config = dataclasses.replace(config, baud=args.baud)
        if args.torque_off:
            config = dataclasses.replace(config, torque_off=True)
        return record_dynamixel(
            model,
            controller,
            args.controller,
            scenario,
            config,
            out,
            geometry_path=args.geometry,
            flush_interval_s=args.flush_interval,
            progress=progress,
        )
    else:
        return record_sim(
            model,
            controller,
            args.controller,
            scenario,
            out,
            realistic=args.realistic,
            perturbation=world,
            geometry_path=args.geometry,
            flush_interval_s=args.flush_interval,
            progress=progress,
        )
