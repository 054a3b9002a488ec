"""``asterisk controllers``: the registered controllers and their parameters."""

from __future__ import annotations

import argparse

from asterisk_logs.cli.common import (
    add_geometry_option,
    add_set_option,
    model_from_args,
    print_json,
    table,
    verb_parser,
)
from asterisk_logs.controllers import REGISTRY, make_controller, parse_overrides

__all__ = ["register"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``controllers`` verb."""
    p = verb_parser(
        sub,
        "controllers",
        "list controllers and their parameters (units, sources)",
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
    names = [args.name] if args.name else list(REGISTRY)
    out = {}
    for name in names:
        ctl = make_controller(name, model, overrides if args.name else {})
        out[name] = ctl.params.describe()
    if args.json:
        print_json(out)
        return 0
    for name, params in out.items():
        print(f"{name}:")
        print(
            table(
                ["parameter", "value", "unit", "source"],
                [[p["name"], f"{p['value']:g}", p["unit"], p["source"]] for p in params],
            )
        )
    return 0
