"""``asterisk replay``: re-run a log through a (modified) controller and report the differences."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from asterisk_logs.cli.common import (
    add_set_option,
    check_output,
    print_json,
    table,
    verb_parser,
)
from asterisk_logs.cli.progress import wanted
from asterisk_logs.controllers import parse_overrides
from asterisk_logs.errors import ParameterError

__all__ = ["register"]

#: SI unit of each report signal (the controller state's fields, both in m or rad or 1).
_SI_UNITS = {
    "p": "m",
    "p_d": "m",
    "e": "m",
    "E": "m",
    "p_ave": "m",
    "e_zsum": "m",
    "z_ref": "m",
    "q_cmd": "rad",
    "q_cmd_returned": "rad",
}
#: SI unit -> (unit on screen, factor): lengths in mm and angles in deg, as the summaries.
_SCREEN_UNITS = {"m": ("mm", 1e3), "rad": ("deg", 180.0 / math.pi), "1": ("1", 1.0)}


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``replay`` verb."""
    p = verb_parser(
        sub,
        "replay",
        "replay a log through a controller (free, forced or resim) and compare with the log",
        "asterisk replay run.mcap --set K1z=0.2 --out replayed.mcap --report report.json",
    )
    p.add_argument("log", help="MCAP log written by asterisk record")
    p.add_argument(
        "--controller",
        help="proposed, previous, pkg.mod:Class or file.py:Class (default: the log's, if it is "
        "built in: code a log names is never run)",
    )
    add_set_option(p)
    p.add_argument(
        "--mode",
        choices=("free", "forced", "resim"),
        default="free",
        help="free (default): the controller's own memory; forced: one step from each logged "
        "state; resim: a new simulated experiment (needs --out), compared with the log",
    )
    p.add_argument(
        "--out", metavar="FILE.mcap", help="write the replay as a log (refuses an existing file)"
    )
    p.add_argument(
        "--report",
        metavar="FILE.json",
        help="write the comparison as JSON (refuses an existing file)",
    )
    p.add_argument(
        "--tolerance",
        type=float,
        default=1e-9,
        help="|Δ| counted as a divergence (m, rad or 1, as the signal; default 1e-9)",
    )
    p.add_argument("--force", action="store_true", help="let --out and --report overwrite")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (stderr)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk replay``."""
    from replay.replay import check_tolerance, load_inputs  # noqa: PLC0415

    check_tolerance(args.tolerance)
    if args.mode == "resim" and not args.out:
        raise ParameterError("--mode resim writes a new experiment", "give --out FILE.mcap")
    log = Path(args.log).resolve()
    for option in ("out", "report"):
        path = getattr(args, option)
        if path is None:
            continue
        if Path(path).resolve() == log:
            raise ParameterError(f"--{option} is the input log", "write to another file")
        check_output(Path(path), args.force, f"--{option}")
    if args.out and args.report and Path(args.out).resolve() == Path(args.report).resolve():
        raise ParameterError("--out and --report are the same file", "give two files")
    overrides = parse_overrides(args.set)
    if args.mode == "resim":
        report = _resim(args, overrides)
    else:
        result = _replay_with_bar(args, overrides)
        report = result.report
        if args.out:
            from replay.output import write_replay_log  # noqa: PLC0415

            write_replay_log(result.inputs or load_inputs(args.log), result, args.out)
    if args.report:
        Path(args.report).write_text(json.dumps(report, indent=2) + "\n")
    if args.json:
        print_json(report)
    else:
        print(_text(report, args.out))
    return 0


def _replay_with_bar(args: argparse.Namespace, overrides: dict[str, str]) -> Any:
    """Free or forced replay, with a bar over the log's ticks on a terminal."""
    from replay.replay import replay  # noqa: PLC0415

    if not wanted(args.no_progress):
        return replay(args.log, args.controller, overrides, args.mode, args.tolerance)
    from tqdm import tqdm  # noqa: PLC0415

    bar = tqdm(unit="tick", desc=f"replaying ({args.mode})", file=sys.stderr)

    def advance(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)

    try:
        return replay(
            args.log, args.controller, overrides, args.mode, args.tolerance, progress=advance
        )
    finally:
        bar.close()


def _resim(args: argparse.Namespace, overrides: dict[str, str]) -> dict[str, Any]:
    """``--mode resim``: a new simulated experiment, with a progress bar, and its report."""
    from replay.replay import build_controller, load_inputs  # noqa: PLC0415
    from replay.resim import compare_resim, resim_spec, resimulate  # noqa: PLC0415

    inputs = load_inputs(args.log)
    ctl = build_controller(inputs, args.controller, overrides)
    bars: list[Any] = []

    def bar(scenario: Any) -> Any:
        if not wanted(args.no_progress):
            return None
        from asterisk_logs.cli.progress import Progress  # noqa: PLC0415

        bars.append(Progress.for_scenario("resimulating", scenario, ctl))
        return bars[-1]

    ref = args.controller or inputs.controller_ref
    spec = resim_spec(inputs, ref, overrides)
    try:
        rec = resimulate(inputs, ctl, ref, args.out, bar, spec)
    finally:
        for b in bars:
            b.close()
    report: dict[str, Any] = compare_resim(inputs, load_inputs(rec.path), args.tolerance)
    report |= {
        "controller": args.controller or inputs.controller_ref,
        "params": {d["name"]: d["value"] for d in ctl.params.describe()},
        "overrides": dict(overrides),
        "stop_reason": rec.outcome.stop_reason or "finished",
    }
    return report


def _text(report: dict[str, Any], out: str | None) -> str:
    ticks = f"{report['ticks']} ticks"
    if "ticks_resim" in report:
        ticks = (
            f"{report['ticks']} ticks compared: the log has {report['ticks_source']}, "
            f"the resimulation {report['ticks_resim']}, {report['stop_reason']}"
        )
    head = (
        f"{report['mode']} replay of {report['source']} ({ticks}) with "
        f"{report['controller']}: "
        + ("identical, bit for bit" if report["identical"] else "differs")
    )
    rows = []
    for name, s in report["signals"].items():
        unit, scale = _SCREEN_UNITS[_SI_UNITS.get(name, "1")]
        rows.append(
            [
                name,
                unit,
                f"{s['max_abs'] * scale:.3g}",
                f"{s['rms'] * scale:.3g}",
                s["first_divergence_tick"],
            ]
        )
    headers = ["signal", "unit", "max |Δ|", "RMS Δ", "first tick |Δ| > tolerance"]
    lines = [
        head,
        table(headers, rows),
        f"tolerance {report['tolerance']:g} in SI (m, rad, 1); lengths shown in mm, angles in "
        "deg; per leg: --json or --report",
    ]
    if out:
        lines.append(f"wrote {out}")
    return "\n".join(lines)
