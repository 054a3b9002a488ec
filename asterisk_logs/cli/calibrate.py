"""``asterisk calibrate``: residuals of the geometry against the paper, and the fit that set it."""

from __future__ import annotations

import argparse
import re
from collections.abc import Callable
from importlib import resources
from pathlib import Path

from asterisk_logs.cli.common import (
    add_geometry_option,
    check_output,
    model_from_args,
    print_json,
    table,
    verb_parser,
)
from asterisk_logs.cli.progress import counter, wanted
from asterisk_logs.errors import GeometryError
from asterisk_logs.geometry import RobotModel

__all__ = ["register", "write_fitted"]

#: Fitted model field -> (TOML section, key); written in mm.
_TOML_KEYS = {
    "body_radius_m": ("body", "radius"),
    "coxa_m": ("leg", "coxa"),
    "femur_m": ("leg", "femur"),
    "tibia_m": ("leg", "tibia"),
    "upper_rung_end_height_m": ("gait", "upper_rung_end_height"),
}


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``calibrate`` verb."""
    p = verb_parser(
        sub,
        "calibrate",
        "compare the geometry with every published number; --fit refits the link lengths",
        "asterisk calibrate --fit --write my-asterisk.toml",
    )
    p.add_argument(
        "--fit", action="store_true", help="run the least-squares fit (about 45 s, a bar on stderr)"
    )
    p.add_argument(
        "--write",
        metavar="FILE.toml",
        help="with --fit: write the fitted geometry to FILE.toml (refuses an existing file)",
    )
    p.add_argument("--force", action="store_true", help="let --write overwrite an existing file")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_geometry_option(p)
    p.set_defaults(func=run)


def _replacer(value_mm: float) -> Callable[[re.Match[str]], str]:
    def repl(m: re.Match[str]) -> str:
        return f'{m.group(1)}{value_mm:.1f}{m.group(3)}mm"'

    return repl


def write_fitted(model: RobotModel, source_text: str, out: Path) -> None:
    """Write ``source_text`` (a geometry TOML) with the fitted values of ``model``, in mm."""
    text = source_text
    for name, (section, key) in _TOML_KEYS.items():
        pattern = re.compile(
            rf"(\[{section}\][^\[]*?^{key}\s*=\s*\{{\s*value\s*=\s*)([-0-9.eE+]+)(\s*,\s*unit\s*=\s*\")mm\"",
            re.MULTILINE | re.DOTALL,
        )
        value = getattr(model, name) * 1e3
        text, n = pattern.subn(_replacer(value), text)
        if n != 1:
            raise GeometryError(
                f"cannot find {section}.{key} given in mm in the geometry file",
                "start from the packaged asterisk.toml",
            )
    out.write_text(text, encoding="utf-8")


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk calibrate``."""
    # scipy.optimize (0.75 s to import) only for this verb, not for every `asterisk` start
    from asterisk_logs.analysis.calibration import FIT_FIELDS, calibrate, residuals  # noqa: PLC0415

    model = model_from_args(args)
    if args.write and not args.fit:
        raise GeometryError("--write needs --fit", "add --fit")
    if args.write:
        check_output(Path(args.write), args.force, "--write", ".toml")
    fitted = model
    if args.fit:
        tick, close = (
            counter("fitting (about 45 s)", "evaluations") if wanted(False) else (None, None)
        )
        try:
            fitted = calibrate(model, progress=tick)
        finally:
            if close is not None:
                close()
    res = residuals(fitted)
    if args.json:
        print_json(
            {
                "fitted": {n: getattr(fitted, n) for n in FIT_FIELDS},
                "residuals": [
                    {
                        "target": r.target,
                        "paper": r.paper,
                        "ours": r.ours,
                        "diff": r.diff,
                        "unit": r.unit,
                        "fitted": r.fitted,
                    }
                    for r in res
                ],
            }
        )
    else:
        print(
            "geometry:", ", ".join(f"{n} = {getattr(fitted, n) * 1e3:.1f} mm" for n in FIT_FIELDS)
        )
        print(
            table(
                ["target", "paper", "ours", "ours-paper", "unit", "fitted"],
                [
                    [r.target, r.paper, r.ours, r.diff, r.unit, "yes" if r.fitted else "no"]
                    for r in res
                ],
            )
        )
    if args.write:
        src = (
            Path(args.geometry).read_text("utf-8")
            if args.geometry
            else resources.files("asterisk_logs").joinpath("data/asterisk.toml").read_text("utf-8")
        )
        write_fitted(fitted, src, Path(args.write))
        print(f"wrote {args.write}")
    return 0
