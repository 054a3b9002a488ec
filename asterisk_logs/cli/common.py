"""Helpers shared by the verbs: geometry option, tables, JSON output."""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from asterisk_logs.geometry import RobotModel, default_model, load_model

if TYPE_CHECKING:
    from asterisk_logs.run import RunSpec

__all__ = [
    "add_geometry_option",
    "add_set_option",
    "check_output",
    "model_from_args",
    "print_json",
    "refuse_overwrite",
    "run_exit",
    "spec_from_args",
    "stop_note",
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


def refuse_overwrite(path: Path, force: bool, option: str = "--out") -> None:
    """Refuse ``path`` when it is a file or a non-empty directory, unless ``force``."""
    from asterisk_logs.errors import ParameterError  # noqa: PLC0415

    if force or not path.exists():
        return
    if path.is_dir() and not any(path.iterdir()):
        return
    what = "a directory that is not empty" if path.is_dir() else "exists"
    raise ParameterError(f"{path} {what}", f"choose another {option} or add --force")


def check_output(
    path: Path, force: bool, option: str, suffix: str | None = None, *, folder: bool = False
) -> None:
    """Refuse an output path before any work: a wrong suffix, a parent folder that does not
    exist, an existing file (or non-empty folder, ``folder``) without ``force``."""
    from asterisk_logs.errors import ParameterError  # noqa: PLC0415

    if suffix is not None and path.suffix != suffix:
        raise ParameterError(f"{option} {path} is not a {suffix} file", f"give FILE{suffix}")
    if not path.parent.is_dir():
        raise ParameterError(
            f"{option} {path}: the folder {path.parent} does not exist",
            "create it, or write elsewhere",
        )
    if path.exists() and path.is_dir() != folder:
        kind = "a folder" if path.is_dir() else "a file"
        raise ParameterError(
            f"{option} {path} is {kind}", f"give {'a folder' if folder else 'a file'} name"
        )
    refuse_overwrite(path, force, option)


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


#: What ``--sim`` sets (recorder/backends.py BACKEND_OPTIONS["sim"]; docs/simulation.md).
SIM_HELP = (
    "a sim backend option, repeatable: compliance_margin, compliance_slope, compliance_punch "
    "[DX-117 counts], hook_gap_m [m] (docs/simulation.md)"
)


def add_sim_option(parser: argparse.ArgumentParser, help_text: str = SIM_HELP) -> None:
    """Add ``--sim NAME=VALUE`` (repeatable options of the simulated world)."""
    parser.add_argument("--sim", action="append", default=[], metavar="NAME=VALUE", help=help_text)


def sim_options(items: Sequence[str]) -> dict[str, str]:
    """``--sim NAME=VALUE`` items as options; an unknown name or a missing ``=`` is refused."""
    from asterisk_logs.errors import ParameterError  # noqa: PLC0415
    from recorder.backends import BACKEND_OPTIONS  # noqa: PLC0415

    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or name not in BACKEND_OPTIONS["sim"]:
            raise ParameterError(
                f"--sim {item}",
                f"give NAME=VALUE, NAME one of {', '.join(sorted(BACKEND_OPTIONS['sim']))}",
            )
        out[name] = value
    return out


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
    widths = [max([len(h), *(len(r[i]) for r in cells)]) for i, h in enumerate(headers)]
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


def add_experiment_options(parser: argparse.ArgumentParser) -> None:
    """``--rungs`` and ``--l``: the climb's length and the ladder's rung spacing."""
    parser.add_argument(
        "--rungs", type=int, metavar="N", help="climb only: rungs to climb (default 3)"
    )
    parser.add_argument("--l", type=float, metavar="MM", help="rung spacing [mm] (default 300)")
    parser.add_argument(
        "--seed",
        type=int,
        metavar="N",
        help="simulation: perturb the world by seed N >= 1 (rungs, ladder tilt, mass, servo "
        "compliance, start posture; docs/simulation.md); default: the nominal world",
    )


def stop_note(summary: dict[str, Any]) -> str | None:
    """One line for stderr when a climb ended before its last lift (None otherwise)."""
    stop = summary.get("gait_stop")
    climbed = summary.get("rungs_climbed")
    if climbed is None or stop == "done":
        return None
    fell = summary.get("stop_reason") if summary.get("fell") else None
    why = fell or stop or summary.get("stop_reason") or "the run's tick budget ran out"
    return f"warning: the climb stopped after {climbed} rung(s): {why}"


#: Exit code of a run that finished (log and summary complete) without doing what was asked:
#: the robot fell, or the climb stopped before its last rung.
EXIT_RUN_FAILED = 3


def run_exit(summary: dict[str, Any], duration_s: float | None) -> tuple[str | None, int]:
    """(line for stderr or None, exit code) of a finished sim or record run.

    A climb cut by the user's ``--duration`` did what was asked (exit 0, a note); a climb that
    stopped early on its own, or a robot that fell, exits :data:`EXIT_RUN_FAILED`.
    """
    fell = bool(summary.get("fell"))
    note = stop_note(summary)
    budget = not fell and summary.get("gait_stop") is None and not summary.get("stop_reason")
    if note is not None and budget and duration_s is not None:
        climbed = summary.get("rungs_climbed")
        return f"note: --duration {duration_s:g} s ended the climb after {climbed} rung(s)", 0
    if note is not None:
        return f"{note} (exit {EXIT_RUN_FAILED})", EXIT_RUN_FAILED
    if fell:
        why = summary.get("stop_reason") or "fell"
        return f"warning: the robot fell: {why} (exit {EXIT_RUN_FAILED})", EXIT_RUN_FAILED
    return None, 0


def spec_from_args(args: argparse.Namespace) -> RunSpec:
    """The run description of ``sim`` or ``record``'s arguments (validated: a bad one raises
    :class:`~asterisk_logs.errors.ParameterError` before any work)."""
    from asterisk_logs.errors import ParameterError  # noqa: PLC0415
    from asterisk_logs.run import RunSpec  # noqa: PLC0415

    spacing = getattr(args, "l", None)
    if spacing is not None and not 100.0 <= spacing <= 600.0:
        raise ParameterError(f"--l {spacing} mm", "give a rung spacing of 100..600 mm")
    options = {
        "port": getattr(args, "port", None),
        "baud": getattr(args, "baud", None),
        "bus_config": getattr(args, "bus_config", None),
        "torque_off": "true" if getattr(args, "torque_off", False) else None,
        **sim_options(getattr(args, "sim", None) or []),
    }
    return RunSpec.from_settings(
        args.set,
        scenario=args.scenario,
        controller=args.controller,
        backend=getattr(args, "backend", "sim"),
        backend_options={k: str(v) for k, v in options.items() if v is not None},
        rungs=args.rungs,
        rung_spacing_m=None if spacing is None else spacing / 1000.0,
        duration_s=args.duration,
        servo="realistic" if args.realistic else "ideal",
        geometry=getattr(args, "geometry", None),
        seed=getattr(args, "seed", None),
    )
