"""``asterisk demo``: the whole loop on the simulator, in one command.

Records the paper's lift (IV-D) with the proposed controller, replays the log through the same
controller with a changed gain, and writes one Rerun recording with both runs overlaid.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from asterisk_logs.cli.common import verb_parser

__all__ = ["register"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``demo`` verb."""
    p = verb_parser(
        sub,
        "demo",
        "record the paper's lift, replay it with a changed gain, view both in Rerun",
        "asterisk demo --out asterisk-demo --set K1z=0.3",
    )
    p.add_argument(
        "--out",
        default="asterisk-demo",
        metavar="DIR",
        help="folder to write the two logs and demo.rrd to (created; files already there are "
        "refused without --force)",
    )
    p.add_argument(
        "--set", default="K1z=0.3", metavar="NAME=VALUE", help="the changed gain (default K1z=0.3)"
    )
    p.add_argument("--force", action="store_true", help="overwrite the demo's files in --out")
    p.set_defaults(func=run)


def _outputs(out: Path, overrides: dict[str, str]) -> tuple[Path, Path, Path]:
    """The original log, the replayed log and the recording the demo writes in ``out``."""
    changed = "_".join(f"{k}{v}" for k, v in overrides.items())
    return out / "paper-lift.mcap", out / f"paper-lift-{changed}.mcap", out / "demo.rrd"


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk demo``."""
    from asterisk_logs.cli.common import check_output  # noqa: PLC0415
    from asterisk_logs.cli.progress import Progress, wanted  # noqa: PLC0415
    from asterisk_logs.controllers import parse_overrides  # noqa: PLC0415
    from asterisk_logs.controllers.state import STATE_SLICES  # noqa: PLC0415
    from asterisk_logs.errors import ParameterError  # noqa: PLC0415
    from asterisk_logs.log.load import open_log  # noqa: PLC0415
    from asterisk_logs.run import RunSpec  # noqa: PLC0415
    from recorder.backends import record  # noqa: PLC0415
    from replay.output import write_replay_log  # noqa: PLC0415
    from replay.replay import load_inputs, replay  # noqa: PLC0415
    from replay.views import build_recording  # noqa: PLC0415

    overrides = parse_overrides([args.set])
    spec = RunSpec(scenario="paper-lift", controller="proposed")
    spec.replace(overrides=overrides).build()  # a bad --set fails before any work
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out {out} is a file", "give a folder for the demo's files")
    original, replayed, rrd = _outputs(out, overrides)
    for path in (original, replayed, rrd):
        if path.parent.is_dir():
            check_output(path, args.force, "--out")
    out.mkdir(parents=True, exist_ok=True)
    run = spec.build()
    bar = Progress(f"1. recording {original.name}", run.scenario.ticks) if wanted(False) else None
    try:
        rec = record(spec, original, experiment=run, progress=bar)
    finally:
        if bar is not None:
            bar.close()
    print(
        f"1. recorded {original}: {rec.outcome.ticks} ticks, body rose "
        f"{(rec.summary['rise_m'] or 0) * 1e3:.1f} mm"
    )
    result = replay(original, overrides=overrides)
    write_replay_log(load_inputs(original), result, replayed)
    sig = result.report["signals"]
    peak = result.values[:, STATE_SLICES["E"]].max() * 1e3
    print(
        f"2. replayed it with {args.set} into {replayed}: identical = "
        f"{result.report['identical']}; p_d differs by up to {sig['p_d']['max_abs'] * 1e3:.2f} mm "
        f"from tick {sig['p_d']['first_divergence_tick']}, peak E "
        f"{peak:.1f} mm vs {rec_peak(original):.1f} mm logged"
    )
    recording, bp = build_recording([original, replayed], [open_log(original), open_log(replayed)])
    recording.save(rrd, default_blueprint=bp)
    print(f"3. wrote {rrd} with both runs overlaid (Fig. 8-10, the robot in 3D)")
    print(f"   open it with: rerun {rrd}")
    print(
        f"   without a display (over SSH): asterisk view {original} {replayed} --web "
        "(prints the address to open)"
    )
    return 0


def rec_peak(path: Path) -> float:
    """Peak E over all legs of a log [mm]."""
    from asterisk_logs.log.load import open_log  # noqa: PLC0415

    state = open_log(path).frame("/controller/state")
    return float(state.filter(like="e_norm/").to_numpy().max() * 1e3)
