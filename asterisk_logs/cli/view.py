"""``asterisk view``: show logs in Rerun (Fig. 8-10, support flags, joints, forces, 3D robot)."""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
import warnings
from pathlib import Path
from typing import IO, Any

from asterisk_logs.cli.common import check_output, verb_parser
from asterisk_logs.errors import AsteriskError, ParameterError

__all__ = [
    "VIEWER_BIND",
    "has_display",
    "register",
    "rerun_cli",
    "serve_web",
    "spawn_viewer",
    "ssh_hint",
    "stream_to_viewer",
    "web_url",
]

#: The address a viewer we start serves on: loopback only (the viewer's default is every
#: interface, 0.0.0.0, which lets anyone on the network read and feed it).
VIEWER_BIND = "127.0.0.1"
#: The port a native viewer listens on, as ``rr.spawn`` uses it (Rerun's default).
VIEWER_PORT = 9876
#: How long ``record --view`` waits for the spawned viewer to accept connections [s].
VIEWER_START_S = 20.0
#: How long ``view --spawn`` watches the native viewer before saying it opened [s]: without a
#: display it exits at once.
VIEWER_SETTLE_S = 3.0
#: The web viewer's HTTP port (Rerun's default).
WEB_PORT = 9090


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``view`` verb."""
    p = verb_parser(
        sub,
        "view",
        "show one or more logs in the Rerun viewer (overlaid, one run per file)",
        "asterisk view run.mcap replayed.mcap --save both.rrd",
    )
    p.add_argument(
        "logs", nargs="+", help="MCAP logs, or campaign folders (asterisk sweep --out DIR)"
    )
    p.add_argument(
        "--where",
        metavar="EXPR",
        help="of a campaign folder, the runs where EXPR holds (as asterisk runs --where), "
        "e.g. \"controller == 'previous' and l >= 320\"; default: every run done",
    )
    p.add_argument(
        "--save",
        metavar="FILE.rrd",
        help="write a Rerun recording with the layout (refuses an existing file); default: a "
        "temporary file (removed after --web)",
    )
    p.add_argument(
        "--spawn", action="store_true", help="open the native Rerun viewer (serving on 127.0.0.1)"
    )
    p.add_argument(
        "--web",
        action="store_true",
        help="serve the web viewer on 127.0.0.1 until Ctrl-C; prints the address to open and "
        "the ssh -L line for a remote machine (no display needed)",
    )
    p.add_argument(
        "--web-port", type=int, default=WEB_PORT, metavar="N", help="--web: HTTP port (9090)"
    )
    p.add_argument(
        "--grpc-port",
        type=int,
        default=VIEWER_PORT,
        metavar="N",
        help="--web: the port the page reads the recording from (9876)",
    )
    p.add_argument("--start", type=float, metavar="S", help="from this time [s] of each log")
    p.add_argument("--end", type=float, metavar="S", help="to this time [s]")
    p.add_argument("--force", action="store_true", help="let --save overwrite an existing file")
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


def has_display() -> bool:
    """Whether a native window can open: on X11/Wayland systems, DISPLAY or WAYLAND_DISPLAY."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def web_url(web_port: int, grpc_port: int) -> str:
    """The address that opens the web viewer on the served recording (the bare port shows
    Rerun's welcome page): the viewer's page with the gRPC proxy as its ``url``."""
    proxy = urllib.parse.quote(f"rerun+http://localhost:{grpc_port}/proxy", safe="")
    return f"http://{VIEWER_BIND}:{web_port}?url={proxy}"


def ssh_hint(web_port: int, grpc_port: int) -> str:
    """The ssh command that forwards both ports from a machine with a browser."""
    host = socket.gethostname()
    return (
        f"ssh -L {web_port}:{VIEWER_BIND}:{web_port} -L {grpc_port}:{VIEWER_BIND}:{grpc_port} "
        f"{os.environ.get('USER') or os.environ.get('LOGNAME') or 'you'}@{host}"
    )


def _check_free(port: int, option: str) -> None:
    with socket.socket() as s:
        try:
            s.bind((VIEWER_BIND, port))
        except OSError as err:
            raise ParameterError(
                f"{option} {port}: {VIEWER_BIND}:{port} is in use ({err.strerror})",
                f"give another {option}, or stop what listens there",
            ) from err


def _stop(proc: subprocess.Popen[Any]) -> None:
    """Stop a viewer we started and everything it forked (the ``rerun`` script forks)."""
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)


def serve_web(rrd: Path, web_port: int, grpc_port: int) -> int:
    """Serve ``rrd`` on the web viewer on loopback until stopped (Ctrl-C, SIGTERM, the viewer
    exiting); the viewer is stopped on every exit path. Returns the exit code."""
    cmd = [rerun_cli(), "--web-viewer", "--bind", VIEWER_BIND, "--port", str(grpc_port)]
    cmd += ["--web-viewer-port", str(web_port), str(rrd)]
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    previous = signal.getsignal(signal.SIGTERM)

    def on_term(*_: object) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_term)
    # The viewer's own log goes to a file: a pipe nobody reads could fill and block it.
    with tempfile.TemporaryFile() as log:
        proc = subprocess.Popen(
            cmd, env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=log
        )
        try:
            _wait_web(proc, log, web_port, grpc_port)
            print(f"serving {rrd} on the web viewer (loopback only); open:")
            print(f"  {web_url(web_port, grpc_port)}")
            print("from another machine, forward both ports first:")
            print(f"  {ssh_hint(web_port, grpc_port)}")
            print("Ctrl-C stops", flush=True)
            return proc.wait()
        finally:
            _stop(proc)
            signal.signal(signal.SIGTERM, previous)


def _wait_web(proc: subprocess.Popen[Any], log: IO[bytes], web_port: int, grpc_port: int) -> None:
    deadline = time.monotonic() + VIEWER_START_S
    while not (_accepts(web_port) and _accepts(grpc_port)):
        if proc.poll() is not None or time.monotonic() > deadline:
            log.seek(0)
            last = log.read().decode(errors="replace").strip().splitlines()[-1:] or ["no output"]
            raise AsteriskError(
                f"the Rerun web viewer did not start on {VIEWER_BIND}:{web_port} ({last[0]})",
                "check --web-port and --grpc-port, or write a file with --save",
            )
        time.sleep(0.1)


def spawn_checked(rrd: Path) -> None:
    """Open ``rrd`` in the native viewer; raise if it exits within :data:`VIEWER_SETTLE_S`."""
    proc = spawn_viewer(str(rrd))
    deadline = time.monotonic() + VIEWER_SETTLE_S
    while proc is not None and time.monotonic() < deadline:
        code = proc.poll()
        if code is not None:
            raise AsteriskError(
                f"the Rerun viewer exited at once (code {code})",
                "without a display use --web (it prints the address and an ssh -L line), or "
                "--save FILE.rrd and open it elsewhere",
            )
        time.sleep(0.1)


def _check_args(args: argparse.Namespace) -> None:
    """Refuse every bad argument before any log is read."""
    for option in ("start", "end"):
        value = getattr(args, option)
        if value is not None and not (math.isfinite(value) and value >= 0):
            raise ParameterError(
                f"--{option} {value}", "give a time [s] from each log's start: finite, >= 0"
            )
    if args.start is not None and args.end is not None and args.end <= args.start:
        raise ParameterError(f"--end {args.end} <= --start {args.start}", "give end > start")
    if args.save:
        check_output(Path(args.save), args.force, "--save", ".rrd")
    if args.web and args.spawn:
        raise ParameterError("--web and --spawn together", "give one of them")
    if args.spawn and not has_display():
        raise ParameterError(
            "--spawn: no display (DISPLAY and WAYLAND_DISPLAY are unset, as over SSH)",
            "use --web: it prints the address to open and the ssh -L line that forwards it",
        )
    for option in ("web_port", "grpc_port"):
        port = getattr(args, option)
        flag = "--" + option.replace("_", "-")
        if not 1 <= port <= 65535:
            raise ParameterError(f"{flag} {port}", "give a TCP port, 1..65535")
        if args.web:
            _check_free(port, flag)
    if args.web_port == args.grpc_port:
        raise ParameterError("--web-port and --grpc-port are the same", "give two ports")


def _expand_campaigns(paths: list[str], where: str | None) -> list[str]:
    """The logs to show: each campaign folder replaced by its done runs' logs (those where
    ``where`` holds); ParameterError if ``where`` is given without a folder or selects none."""
    from asterisk_logs.campaign import runs  # noqa: PLC0415
    from asterisk_logs.campaign.catalogue import CATALOGUE  # noqa: PLC0415

    out: list[str] = []
    folders = [p for p in paths if (Path(p) / CATALOGUE).is_file()]
    if where is not None and not folders:
        raise ParameterError(
            "--where without a campaign folder", f"give a folder that holds {CATALOGUE}"
        )
    for p in paths:
        if p not in folders:
            out.append(p)
            continue
        rows = runs(p, where)
        done = rows[(rows["status"] == "done") & rows["log"].notna()]
        if done.empty:
            raise ParameterError(
                f"{p}: no run done{'' if where is None else f' where {where}'}",
                "see the campaign's runs with asterisk runs DIR",
            )
        out += [str(Path(p) / str(log)) for log in done["log"]]
    return out


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk view``."""
    from asterisk_logs.log.load import open_log  # noqa: PLC0415
    from replay.views import build_recording  # noqa: PLC0415

    _check_args(args)
    args.logs = _expand_campaigns(args.logs, args.where)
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
    temp = None if args.save else Path(tempfile.mkdtemp(prefix="asterisk-view-"))
    out = Path(args.save) if args.save else Path(str(temp)) / "view.rrd"
    keep = not args.web  # a plain run's file is its product; a spawned viewer reads it
    try:
        rec.save(out, default_blueprint=bp)
        if args.web:
            return serve_web(out, args.web_port, args.grpc_port)
        if args.spawn:
            spawn_checked(out)
            print(f"opened {out} in the Rerun viewer")
            return 0
    except BaseException:
        keep = False
        raise
    finally:
        if temp is not None and not keep:
            shutil.rmtree(temp, ignore_errors=True)
    print(f"wrote {out}; open it with: rerun {out} (without a display: asterisk view --web)")
    return 0
