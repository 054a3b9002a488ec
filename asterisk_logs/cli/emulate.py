"""``asterisk emulate``: a DX-117 bus on a pseudo-terminal, until stopped."""

from __future__ import annotations

import argparse
import signal
import threading

from asterisk_logs.cli.common import verb_parser

__all__ = ["register"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``emulate`` verb."""
    p = verb_parser(
        sub,
        "emulate",
        "emulate the robot's 18 DX-117 servos (Protocol 1.0) on a pseudo-terminal",
        "asterisk emulate --faults drop=0.01,corrupt=0.005,late=0.002",
    )
    p.add_argument("--baud", type=int, default=1_000_000, help="the servos' baud rate")
    p.add_argument("--return-delay", type=int, default=0, help="return delay time (x 2 µs)")
    p.add_argument("--faults", default="", help="drop=P,corrupt=P,late=P,wrong_id=P,error=P")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk emulate``."""
    from sim.emulator import BusEmulator, parse_faults  # noqa: PLC0415

    faults = parse_faults(args.faults)
    stop = threading.Event()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.set())
    with BusEmulator(baud=args.baud, faults=faults, return_delay=args.return_delay) as bus:
        print(bus.path, flush=True)
        print(
            f"serving 18 DX-117 servos at {args.baud} bps on {bus.path}; Ctrl-C stops", flush=True
        )
        while not stop.wait(0.5):
            pass
        print(f"stopped: {bus.stats}", flush=True)
    return 0
