"""``asterisk bus scan|calibrate|check``: the first hour on the robot's Dynamixel bus."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

from asterisk_logs.cli.common import (
    add_geometry_option,
    check_output,
    model_from_args,
    print_json,
    table,
    verb_parser,
)
from asterisk_logs.errors import ParameterError

__all__ = ["register"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``bus`` verb."""
    p = verb_parser(
        sub,
        "bus",
        "the robot's servo bus: find the servos, calibrate zeros and signs, check them",
        "asterisk bus scan --port /dev/ttyUSB0\n"
        "  asterisk bus calibrate --port /dev/ttyUSB0 --out bus.toml\n"
        "  asterisk bus check --bus-config bus.toml",
    )
    p.add_argument(
        "action",
        choices=("scan", "calibrate", "check"),
        help="scan: every servo that answers, and the expected ids missing; calibrate: torque "
        "off, zeros and signs captured by hand into --out; check: each joint's angle through "
        "--bus-config against the reference posture",
    )
    p.add_argument("--port", help="serial port (default: the --bus-config's)")
    p.add_argument("--baud", type=int, help="baud rate (default: the --bus-config's, 1000000)")
    p.add_argument(
        "--bus-config", metavar="FILE.toml", help="expected ids (scan, calibrate); zeros (check)"
    )
    p.add_argument(
        "--max-id", type=int, default=252, metavar="N", help="scan: ids 0..N (default 252)"
    )
    p.add_argument(
        "--out",
        metavar="FILE.toml",
        help="calibrate: the bus config to write (refuses an existing file)",
    )
    p.add_argument("--force", action="store_true", help="let --out overwrite an existing file")
    p.add_argument("--json", action="store_true", help="print JSON (scan, check)")
    add_geometry_option(p)
    p.set_defaults(func=run)


def _config(args: argparse.Namespace) -> Any:
    from asterisk_logs.dynamixel.backend import DynamixelConfig, load_config  # noqa: PLC0415

    if args.bus_config:
        config = load_config(args.bus_config, port=args.port)
    elif args.port:
        config = DynamixelConfig(args.port)
    else:
        raise ParameterError(f"bus {args.action} needs --port", "give the bus's serial port")
    return dataclasses.replace(config, baud=args.baud) if args.baud else config


def _check_args(args: argparse.Namespace) -> None:
    if not 0 <= args.max_id <= 252:
        raise ParameterError(f"--max-id {args.max_id}", "give 0..252 (253 is not an id)")
    if args.action == "calibrate":
        if not args.out:
            raise ParameterError("bus calibrate writes a bus config", "give --out FILE.toml")
        check_output(Path(args.out), args.force, "--out", ".toml")
    elif args.out:
        raise ParameterError(f"--out with bus {args.action}", "only bus calibrate writes a file")
    if args.action == "check" and not args.bus_config:
        raise ParameterError("bus check reads zeros and signs", "give --bus-config bus.toml")


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk bus``."""
    _check_args(args)
    config = _config(args)
    return {"scan": _scan, "calibrate": _calibrate, "check": _check}[args.action](args, config)


def _scan(args: argparse.Namespace, config: Any) -> int:
    from asterisk_logs.cli.progress import counter, wanted  # noqa: PLC0415
    from asterisk_logs.dynamixel.setup import scan, scan_report  # noqa: PLC0415

    tick, close = counter("pinging", "ids") if wanted(args.json) else (None, None)
    try:
        found = scan(config.port, config.baud, range(args.max_id + 1), tick)
    finally:
        if close is not None:
            close()
    report = scan_report(found, config.ids)
    if args.json:
        print_json(report)
    else:
        keys = ("id", "model", "firmware", "voltage_v", "temperature_c")
        rows = [[*(s[k] for k in keys), ", ".join(s["errors"]) or "none"] for s in report["found"]]
        print(f"{len(found)} servo(s) on {config.port} at {config.baud} bps:")
        print(table(["id", "model", "firmware", "voltage [V]", "temp [°C]", "errors"], rows))
        expected = len(config.ids)
        print(f"missing of the {expected} expected ids: {report['missing'] or 'none'}")
        if report["unexpected"]:
            print(f"not in the config: {report['unexpected']}")
        if report["not_dx117"]:
            print(f"not DX-117 (model 117): {report['not_dx117']}")
    return 0 if not (report["missing"] or report["not_dx117"]) else 3


def _calibrate(args: argparse.Namespace, config: Any) -> int:
    from asterisk_logs.dynamixel.setup import calibrate, config_toml  # noqa: PLC0415

    def ask(text: str) -> None:
        input(f"{text}; then press Enter ")

    calibrated = calibrate(config, ask)
    Path(args.out).write_text(config_toml(calibrated), encoding="utf-8")
    print(f"wrote {args.out}: zeros {list(calibrated.zeros)}, signs {list(calibrated.signs)}")
    print(f"check it: asterisk bus check --bus-config {args.out}")
    return 0


def _check(args: argparse.Namespace, config: Any) -> int:
    from asterisk_logs.dynamixel.setup import check  # noqa: PLC0415

    rows = check(config, model_from_args(args))
    keys = ("id", "leg", "joint", "count", "angle_deg", "reference_deg", "off_deg")
    if args.json:
        print_json(rows)
    else:
        print("each joint against the reference posture (all joints 0), torque untouched:")
        print(
            table(
                ["id", "leg", "joint", "count", "angle [deg]", "reference", "off [deg]", "range"],
                [[*(r[k] for k in keys), "ok" if r["in_range"] else "OUTSIDE"] for r in rows],
            )
        )
    return 0
