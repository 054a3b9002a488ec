"""``asterisk controllers``: the registered controllers and their parameters."""

from __future__ import annotations

import argparse
import shutil
import textwrap
from typing import Any

from asterisk_logs.cli.common import (
    add_geometry_option,
    add_set_option,
    model_from_args,
    print_json,
    table,
    verb_parser,
)
from asterisk_logs.controllers import REGISTRY, make_controller, parse_overrides
from asterisk_logs.errors import ParameterError

__all__ = ["register"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``controllers`` verb."""
    p = verb_parser(
        sub,
        "controllers",
        "list controllers and their parameters (units, ranges, sources); writes nothing",
        "asterisk controllers proposed --set K1z=0.2",
    )
    p.add_argument(
        "name",
        nargs="?",
        help="proposed, previous, package.module:Class or path/file.py:Class (default: all)",
    )
    add_set_option(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    add_geometry_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk controllers``."""
    model = model_from_args(args)
    overrides = parse_overrides(args.set)
    if overrides and not args.name:
        raise ParameterError(
            f"--set {' '.join(args.set)} without a controller name",
            f"name the controller, e.g. asterisk controllers proposed --set {args.set[0]}",
        )
    names = [args.name] if args.name else list(REGISTRY)
    out = {}
    for name in names:
        ctl = make_controller(name, model, overrides if args.name else {})
        out[name] = ctl.params.describe()
    if args.json:
        print_json(out)
        return 0
    width = min(shutil.get_terminal_size((100, 24)).columns, 120)
    for name, params in out.items():
        print(f"{name}:")
        print(_params_text(params, width))
    return 0


def _range_text(p: dict[str, Any]) -> str:
    if p["range"] is None:
        return "—"
    lo, hi = p["range"]
    return f"{lo:g}..{hi:g}"


def _params_text(params: list[dict[str, Any]], width: int) -> str:
    """The parameters as a table, each source wrapped under its row to ``width`` columns."""
    rows = [[p["name"], f"{p['value']:g}", p["unit"], _range_text(p)] for p in params]
    lines = table(["parameter", "value", "unit", "range"], rows).splitlines()
    out = lines[:2]
    for line, p in zip(lines[2:], params, strict=True):
        out.append(line)
        out += textwrap.wrap(p["source"], width, initial_indent="    ", subsequent_indent="    ")
    return "\n".join(out)
