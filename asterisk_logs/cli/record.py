"""``asterisk record``: run an experiment and write its MCAP log."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from asterisk_logs.cli.common import (
    add_experiment_options,
    add_geometry_option,
    add_set_option,
    add_sim_option,
    check_output,
    print_json,
    run_exit,
    spec_from_args,
    verb_parser,
)
from asterisk_logs.cli.progress import Progress, wanted
from asterisk_logs.errors import ParameterError
from asterisk_logs.loop import TickEvent
from asterisk_logs.scenarios import SCENARIOS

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
    add_sim_option(p)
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
    note = _check_args(args, out)
    from recorder.backends import check_options, record  # noqa: PLC0415

    spec = spec_from_args(args)
    check_options(spec)
    if note is not None:
        print(note, file=sys.stderr)
    run = spec.build()
    progress = None
    if wanted(args.no_progress):
        progress = Progress.for_scenario(f"recording {out.name}", run.scenario, run.controller)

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
        live = LiveView(rec, run.model, run=out.stem)
    observers = [o for o in (progress, live) if o is not None]

    def observe(event: TickEvent) -> None:
        for o in observers:
            o(event)

    result = record(
        spec,
        out,
        experiment=run,
        flush_interval_s=args.flush_interval,
        progress=observe if observers else None,
    )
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


def _check_args(args: argparse.Namespace, out: Path) -> str | None:
    """Refuse every bad or ignored argument before any work; the note to print when the
    scenario was not given (after the run description is checked too)."""
    check_output(out, args.force, "--out")
    if args.view_save:
        if Path(args.view_save).resolve() == out.resolve():
            raise ParameterError("--view-save is the --out log", "give another FILE.rrd")
        check_output(Path(args.view_save), args.force, "--view-save", ".rrd")
    if args.view and args.view_save:
        raise ParameterError("--view and --view-save together", "give one of them")
    if args.baud is not None:
        from asterisk_logs.dynamixel.table import baud_register  # noqa: PLC0415

        baud_register(args.baud)
    if not (math.isfinite(args.flush_interval) and args.flush_interval > 0):
        raise ParameterError(
            f"--flush-interval {args.flush_interval}", "give a positive number of seconds"
        )
    if args.scenario is None:
        args.scenario = "paper-lift"
        return "note: no --scenario given: recording paper-lift (the paper's lift, IV-D)"
    return None
