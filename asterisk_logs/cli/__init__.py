"""The ``asterisk`` command: one verb per job, each a thin layer over plain functions."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence

from asterisk_logs import __version__
from asterisk_logs.cli import (
    analyze,
    bus,
    calibrate,
    controllers,
    demo,
    emulate,
    logs,
    paper,
    record,
    replay,
    runs,
    sim,
    sweep,
    view,
)
from asterisk_logs.errors import AsteriskError

__all__ = ["main"]

#: verb -> function adding its subparser (the subparser's ``func`` default runs it).
VERBS: dict[str, Callable[[argparse._SubParsersAction[argparse.ArgumentParser]], None]] = {
    "analyze": analyze.register,
    "paper": paper.register,
    "calibrate": calibrate.register,
    "controllers": controllers.register,
    "sim": sim.register,
    "record": record.register,
    "logs": logs.register,
    "replay": replay.register,
    "sweep": sweep.register,
    "runs": runs.register,
    "view": view.register,
    "demo": demo.register,
    "emulate": emulate.register,
    "bus": bus.register,
}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every verb."""
    parser = argparse.ArgumentParser(
        prog="asterisk",
        description="Record, replay and analyse ASTERISK ladder-climbing experiments.",
        epilog="example:\n  asterisk analyze forces --l 300 --d 100\n\n"
        "run 'asterisk <verb> --help' for the options of a verb",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"asterisk-logs {__version__}")
    sub = parser.add_subparsers(dest="verb", metavar="<verb>", required=True)
    for register in VERBS.values():
        register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``asterisk`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.func(args)
    except AsteriskError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of our output went away (| head): stop quietly.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
