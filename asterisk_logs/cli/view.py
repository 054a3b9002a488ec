"""``asterisk view``: show logs in Rerun (Fig. 8-10, support flags, joints, forces, 3D robot)."""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from asterisk_logs.cli.common import verb_parser
from asterisk_logs.errors import AsteriskError, ParameterError

__all__ = ["register", "rerun_cli"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``view`` verb."""
    p = verb_parser(
        sub,
        "view",
        "show one or more logs in the Rerun viewer (overlaid, one run per file)",
        "asterisk view run.mcap replayed.mcap --save both.rrd",
    )
    p.add_argument("logs", nargs="+", help="MCAP logs")
    p.add_argument("--save", metavar="FILE.rrd", help="write a Rerun recording with the layout")
    p.add_argument("--spawn", action="store_true", help="open the native Rerun viewer")
    p.add_argument("--web", action="store_true", help="serve the web viewer on 127.0.0.1")
    p.add_argument("--start", type=float, metavar="S", help="from this time [s] of each log")
    p.add_argument("--end", type=float, metavar="S", help="to this time [s]")
    p.set_defaults(func=run)


def rerun_cli() -> str:
    """The ``rerun`` executable of rerun-sdk (beside this Python, or on PATH)."""
    path = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    exe = shutil.which("rerun", path=path)
    if exe is None:
        raise AsteriskError("the rerun viewer is not installed", "pip install rerun-sdk")
    return exe


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk view``."""
    from asterisk_logs.log.load import open_log  # noqa: PLC0415
    from replay.views import build_recording  # noqa: PLC0415

    if args.start is not None and args.end is not None and args.end <= args.start:
        raise ParameterError(f"--end {args.end} <= --start {args.start}", "give end > start")
    logs = [open_log(p, strict=True) for p in args.logs]
    for path, log in zip(args.logs, logs, strict=True):
        if "/controller/state" not in log.topics or "/joint_states" not in log.topics:
            raise ParameterError(
                f"{path} has no /controller/state or /joint_states",
                "view logs written by asterisk record or asterisk replay",
            )
    rec, bp = build_recording(args.logs, logs, args.start, args.end)
    out = Path(args.save) if args.save else None
    if out is None:
        out = Path(tempfile.mkdtemp(prefix="asterisk-view-")) / "view.rrd"
    rec.save(out, default_blueprint=bp)
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    if args.web:
        print(f"serving {out} on the web viewer at 127.0.0.1 (Ctrl-C stops)")
        cmd = [rerun_cli(), "--web-viewer", "--bind", "127.0.0.1", str(out)]
        return subprocess.call(cmd, env=env)
    if args.spawn:
        subprocess.Popen([rerun_cli(), str(out)], env=env, start_new_session=True)
        print(f"opened {out} in the Rerun viewer")
        return 0
    print(f"wrote {out}; open it with: rerun {out}")
    return 0
