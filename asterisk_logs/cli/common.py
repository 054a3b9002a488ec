"""Helpers shared by the verbs: geometry option, tables, JSON output."""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from typing import Any

from asterisk_logs.geometry import RobotModel, default_model, load_model

__all__ = [
    "add_geometry_option",
    "add_set_option",
    "model_from_args",
    "print_json",
    "table",
    "verb_parser",
]


def verb_parser(
    sub: argparse._SubParsersAction[argparse.ArgumentParser],
    name: str,
    help_text: str,
    example: str,
) -> argparse.ArgumentParser:
    """A subparser whose --help ends with an example."""
    return sub.add_parser(
        name,
        help=help_text,
        description=help_text,
        epilog=f"example:\n  {example}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def add_geometry_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--geometry FILE``."""
    parser.add_argument(
        "--geometry",
        metavar="FILE",
        help="robot geometry TOML (default: the packaged, calibrated asterisk.toml)",
    )


def add_set_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--set NAME=VALUE`` (repeatable controller parameter overrides)."""
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a controller parameter (SI units), repeatable",
    )


def model_from_args(args: argparse.Namespace) -> RobotModel:
    """The model named by ``--geometry``, or the default."""
    path = getattr(args, "geometry", None)
    return load_model(path) if path else default_model()


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return "—" if math.isnan(value) else f"{value:.1f}"
    if value is None:
        return "—"
    return str(value)


def table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """Format rows as a plain aligned text table."""
    cells = [[_cell(v) for v in row] for row in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) for i, h in enumerate(headers)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(headers, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in cells]
    return "\n".join(lines)


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    return value


def print_json(obj: Any) -> None:
    """Print ``obj`` as JSON (NaN becomes null)."""
    print(json.dumps(_clean(obj), indent=2))
