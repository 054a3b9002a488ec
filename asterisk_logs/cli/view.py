"""``asterisk view``: show logs in Rerun (Fig. 8-10, support flags, joints, forces, 3D robot)."""

from __future__ import annotations

import argparse
import math
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

from asterisk_logs.cli.common import refuse_overwrite, verb_parser
from asterisk_logs.errors import AsteriskError, ParameterError

__all__ = ["VIEWER_BIND", "register", "rerun_cli", "spawn_viewer", "stream_to_viewer"]

#: The address a viewer we start serves on: loopback only (the viewer's default is every
#: interface, 0.0.0.0, which lets anyone on the network read and feed it).
VIEWER_BIND = "127.0.0.1"
#: The port a native viewer listens on, as ``rr.spawn`` uses it (Rerun's default).
VIEWER_PORT = 9876
#: How long ``record --view`` waits for the spawned viewer to accept connections [s].
VIEWER_START_S = 20.0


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
    p.add_argument(
        "--spawn", action="store_true", help="open the native Rerun viewer (serving on 127.0.0.1)"
    )
    p.add_argument("--web", action="store_true", help="serve the web viewer on 127.0.0.1")
    p.add_argument("--start", type=float, metavar="S", help="from this time [s] of each log")
    p.add_argument("--end", type=float, metavar="S", help="to this time [s]")
    p.add_argument("--force", action="store_true", help="overwrite --save")
    p.set_defaults(func=run)


def rerun_cli() -> str:
    """The ``rerun`` executable of rerun-sdk (beside this Python, or on PATH)."""
    path = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    exe = shutil.which("rerun", path=path)
    if exe is None:
        raise AsteriskError("the rerun viewer is not installed", "pip install rerun-sdk")
    return exe


def spawn_viewer(*args: str, port: int | None = None) -> subprocess.Popen[Any]:
    """Start the native Rerun viewer on ``args`` (files, flags), serving on loopback only."""
    cmd = [rerun_cli(), "--bind", VIEWER_BIND]
    if port is not None:
        cmd += ["--port", str(port)]
    env = {**os.environ, "RERUN_ANALYTICS": "0", "RERUN_APP_ONLY": "true"}
    return subprocess.Popen([*cmd, *args], env=env, start_new_session=True)


def _accepts(port: int) -> bool:
    try:
        with socket.create_connection((VIEWER_BIND, port), timeout=0.2):
            return True
    except OSError:
        return False


def stream_to_viewer(rec: Any, port: int | None = None) -> None:
    """Stream the Rerun recording ``rec`` to a native viewer on loopback: ``rr.spawn`` with the
    viewer bound to :data:`VIEWER_BIND` (a viewer already listening there is reused)."""
    port = VIEWER_PORT if port is None else port
    if not _accepts(port):
        viewer = spawn_viewer("--expect-data-soon", port=port)
        deadline = time.monotonic() + VIEWER_START_S
        while not _accepts(port):
            if viewer.poll() is not None or time.monotonic() > deadline:
                raise AsteriskError(
                    f"the Rerun viewer did not start on {VIEWER_BIND}:{port}",
                    "check that a display is available, or stream to a file with --view-save",
                )
            time.sleep(0.1)
    rec.connect_grpc(f"rerun+http://{VIEWER_BIND}:{port}/proxy")


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk view``."""
    from asterisk_logs.log.load import open_log  # noqa: PLC0415
    from replay.views import build_recording  # noqa: PLC0415

    for option in ("start", "end"):
        value = getattr(args, option)
        if value is not None and not (math.isfinite(value) and value >= 0):
            raise ParameterError(
                f"--{option} {value}", "give a time [s] from each log's start: finite, >= 0"
            )
    if args.start is not None and args.end is not None and args.end <= args.start:
        raise ParameterError(f"--end {args.end} <= --start {args.start}", "give end > start")
    if args.save:
        save = Path(args.save)
        if save.suffix != ".rrd":
            raise ParameterError(f"--save {save} is not an .rrd file", "give FILE.rrd")
        if not save.parent.is_dir():
            raise ParameterError(
                f"--save {save}: the folder {save.parent} does not exist",
                "create it, or save elsewhere",
            )
        refuse_overwrite(save, args.force, "--save")
    logs = [open_log(p, strict=True) for p in args.logs]
    for path, log in zip(args.logs, logs, strict=True):
        if "/controller/state" not in log.topics or "/joint_states" not in log.topics:
            raise ParameterError(
                f"{path} has no /controller/state or /joint_states",
                "view logs written by asterisk record or asterisk replay",
            )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rec, bp = build_recording(args.logs, logs, args.start, args.end)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    out = Path(args.save) if args.save else None
    if out is None:
        out = Path(tempfile.mkdtemp(prefix="asterisk-view-")) / "view.rrd"
    rec.save(out, default_blueprint=bp)
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    if args.web:
        print(f"serving {out} on the web viewer at {VIEWER_BIND} (Ctrl-C stops)")
        cmd = [rerun_cli(), "--web-viewer", "--bind", VIEWER_BIND, str(out)]
        return subprocess.call(cmd, env=env)
    if args.spawn:
        spawn_viewer(str(out))
        print(f"opened {out} in the Rerun viewer")
        return 0
    print(f"wrote {out}; open it with: rerun {out}")
    return 0
