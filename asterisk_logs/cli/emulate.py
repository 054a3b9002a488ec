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
        "emulate the robot's 18 DX-117 servos (Protocol 1.0) on a pseudo-terminal until stopped; "
        "writes nothing",
        "asterisk emulate --faults drop=0.01,corrupt=0.005,late=0.002",
    )
    p.add_argument(
        "--baud",
        type=int,
        default=1_000_000,
        help="the servos' baud rate, 2000000 / (n + 1) for n = 0..254 (default 1000000)",
    )
    p.add_argument(
        "--return-delay", type=int, default=0, help="return delay time, 0..254 (x 2 µs; default 0)"
    )
    p.add_argument("--faults", default="", help="drop=P,corrupt=P,late=P,wrong_id=P,error=P")
    p.add_argument(
        "--sim",
        choices=("hold", "paper-lift"),
        help="software in the loop: the servos drive the MuJoCo robot, hanging in the start "
        "posture of the lift (both scenarios start there; the recorder picks the motion)",
    )
    p.add_argument("--realistic", action="store_true", help="realistic servo model (--sim)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk emulate``."""
    from asterisk_logs.dynamixel.emulator import BusEmulator, parse_faults  # noqa: PLC0415
    from asterisk_logs.dynamixel.table import baud_register, check_return_delay  # noqa: PLC0415
    from asterisk_logs.errors import ParameterError  # noqa: PLC0415

    baud_register(args.baud)
    check_return_delay(args.return_delay)
    if args.realistic and not args.sim:
        raise ParameterError(
            "--realistic without --sim",
            "add --sim hold|paper-lift (the ideal servos have no realistic model)",
        )
    faults = parse_faults(args.faults)
    model = None
    if args.sim:
        from asterisk_logs.geometry import default_model  # noqa: PLC0415
        from sim.sil import SilModel  # noqa: PLC0415

        model = SilModel(default_model(), realistic=args.realistic)
    stop = threading.Event()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.set())
    with BusEmulator(
        baud=args.baud, faults=faults, return_delay=args.return_delay, model=model
    ) as bus:
        print(bus.path, flush=True)
        print(
            f"serving 18 DX-117 servos at {args.baud} bps on {bus.path}; Ctrl-C stops", flush=True
        )
        while not stop.wait(0.5):
            pass
        print(f"stopped: {bus.stats}", flush=True)
        if model is not None:
            z = model.backend.truth().body_pos[2] - model.z0
            print(f"the simulated body rose {z * 1e3:.1f} mm", flush=True)
    return 0
