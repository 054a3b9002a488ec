"""``asterisk replay``: re-run a log through a (modified) controller and report the differences."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from asterisk_logs.cli.common import (
    add_set_option,
    print_json,
    refuse_overwrite,
    table,
    verb_parser,
)
from asterisk_logs.controllers import parse_overrides
from asterisk_logs.errors import ParameterError

__all__ = ["register"]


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
    p.add_argument("--mode", choices=("free", "forced", "resim"), default="free")
    p.add_argument("--out", metavar="FILE.mcap", help="write the replay as a log")
    p.add_argument("--report", metavar="FILE.json", help="write the comparison as JSON")
    p.add_argument("--tolerance", type=float, default=1e-9, help="|Δ| counted as a divergence")
    p.add_argument("--force", action="store_true", help="overwrite --out")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk replay``."""
    from replay.replay import build_controller, check_tolerance, load_inputs, replay  # noqa: PLC0415

    check_tolerance(args.tolerance)
    if args.out:
        refuse_overwrite(Path(args.out), args.force)
    if Path(args.out or "").resolve() == Path(args.log).resolve():
        raise ParameterError("--out is the input log", "write the replay to another file")
    overrides = parse_overrides(args.set)
    if args.mode == "resim":
        if not args.out:
            raise ParameterError("--mode resim writes a new experiment", "give --out FILE.mcap")
        from replay.resim import resimulate  # noqa: PLC0415

        inputs = load_inputs(args.log)
        ctl = build_controller(inputs, args.controller, overrides)
        rec = resimulate(inputs, ctl, args.controller or inputs.controller_ref, args.out)
        reason = rec.outcome.stop_reason or "finished"
        print(f"wrote {rec.path}: {rec.outcome.ticks} ticks ({reason})")
        return 0
    result = replay(args.log, args.controller, overrides, args.mode, args.tolerance)
    report = result.report
    if args.out:
        from replay.output import write_replay_log  # noqa: PLC0415
        from replay.replay import load_inputs as _inputs  # noqa: PLC0415

        write_replay_log(_inputs(args.log), result, args.out)
    if args.report:
        Path(args.report).write_text(json.dumps(report, indent=2) + "\n")
    if args.json:
        print_json(report)
    else:
        print(_text(report, args.out))
    return 0


def _text(report: dict[str, Any], out: str | None) -> str:
    head = (
        f"{report['mode']} replay of {report['source']} ({report['ticks']} ticks) with "
        f"{report['controller']}: "
        + ("identical, bit for bit" if report["identical"] else "differs")
    )
    rows = [
        [name, f"{s['max_abs']:.3g}", f"{s['rms']:.3g}", s["first_divergence_tick"]]
        for name, s in report["signals"].items()
    ]
    lines = [head, table(["signal", "max |Δ|", "RMS Δ", "first tick |Δ| > tol"], rows)]
    if out:
        lines.append(f"wrote {out}")
    return "\n".join(lines)
