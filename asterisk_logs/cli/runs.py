"""``asterisk runs``: query and plot the catalogue of a campaign folder."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from asterisk_logs.cli.common import check_output, print_json, table, verb_parser
from asterisk_logs.errors import ParameterError

__all__ = ["register"]

#: Metrics shown by default, when the catalogue has them.
DEFAULT_METRICS = (
    "peak_E_mm",
    "peak_ez_mm",
    "rise_m",
    "fell",
    "rungs_climbed",
    "identical",
    "first_divergence_tick",
    "first_divergent_signal",
    "wall_s",
)


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``runs`` verb."""
    p = verb_parser(
        sub,
        "runs",
        "list, filter and plot the runs of a campaign folder (its runs.parquet); writes "
        "nothing but --out",
        "asterisk runs gains --where \"controller == 'proposed' and peak_E_mm < 25\" --csv\n"
        "  asterisk runs gains --plot peak_E_mm --x K1z --by controller --out map.png",
    )
    p.add_argument("folder", metavar="DIR", help="a campaign folder (asterisk sweep --out)")
    p.add_argument(
        "--where",
        metavar="EXPR",
        help="keep the rows where EXPR holds (pandas query: l_mm > 300 and status == 'done')",
    )
    p.add_argument("--columns", metavar="A,B,...", help="the columns to show (default: a few)")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="print the rows as JSON (every column)")
    fmt.add_argument("--csv", action="store_true", help="print the rows as CSV (every column)")
    p.add_argument("--plot", metavar="METRIC", help="plot METRIC (needs --x and --out)")
    p.add_argument("--x", metavar="PARAM", help="the plot's x axis")
    p.add_argument("--by", metavar="PARAM", help="one line per value of PARAM")
    p.add_argument("--out", metavar="FILE.png", help="where --plot writes (refuses an existing)")
    p.add_argument("--force", action="store_true", help="let --out overwrite")
    p.set_defaults(func=run)


def _check(args: argparse.Namespace) -> None:
    plot_only = {"--x": args.x, "--by": args.by, "--out": args.out}
    if args.plot is None:
        given = [k for k, v in plot_only.items() if v]
        if given:
            raise ParameterError(f"{', '.join(given)} without --plot", "add --plot METRIC")
        return
    if not args.x or not args.out:
        raise ParameterError("--plot needs --x PARAM and --out FILE.png", "give both")
    if args.json or args.csv:
        raise ParameterError("--plot with --json/--csv", "plot or print, not both")
    check_output(Path(args.out), args.force, "--out", ".png")


def _shown(frame: Any) -> list[str]:
    """Default columns: id, status, the parameters that vary, the metrics it has, error."""
    import pandas as pd  # noqa: PLC0415

    metrics = [c for c in DEFAULT_METRICS if c in frame.columns]
    bookkeeping = {"run_id", "kind", "status", "error", "log", "host", "wall_s", "description"}
    skip = bookkeeping | set(metrics) | _metric_like(frame)
    params = [
        c
        for c in frame.columns
        if c not in skip
        and not c.startswith(("peak_", "max_abs_"))
        and frame[c].astype(str).nunique(dropna=False) > 1
    ]
    if "log_name" in frame.columns and "log_name" not in params:
        params.insert(0, "log_name")
    error = ["error"] if "error" in frame.columns and bool(pd.notna(frame["error"]).any()) else []
    return ["run_id", "status", *params, *metrics, *error]


def _metric_like(frame: Any) -> set[str]:
    """Columns a task returns (every row of the summary, not a parameter)."""
    known = {
        "ticks", "stop_reason", "rise_m", "messages", "fell", "rungs_climbed", "gait_stop",
        "peak_E_leg", "peak_torque_Nm", "saturated_servo_max_fraction", "identical",
        "diverged", "first_divergence_tick", "first_divergent_signal", "controller_used",
        "phases_and_roles_identical", "overrides", "tolerance", "replay_mode", "log_source",
        "log_sha256", "backend", "geometry",
    }  # fmt: skip
    return {c for c in frame.columns if c in known}


def _text(value: Any) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        return "—" if math.isnan(value) else f"{value:.4g}"
    return str(value)


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk runs``."""
    from asterisk_logs.campaign import plot_metric, runs  # noqa: PLC0415

    _check(args)
    frame = runs(args.folder, args.where)
    if args.plot:
        path = plot_metric(frame, args.plot, args.x, args.by, args.out)
        print(f"wrote {path} ({int((frame['status'] == 'done').sum())} done runs)")
        return 0
    if args.csv:
        frame.to_csv(sys.stdout, index=False)
        return 0
    if args.json:
        print_json(frame.astype(object).where(frame.notna(), None).to_dict("records"))
        return 0
    columns = _shown(frame) if not args.columns else [c.strip() for c in args.columns.split(",")]
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise ParameterError(
            f"--columns {', '.join(missing)}: not in the catalogue",
            f"choose from {', '.join(map(str, frame.columns))}",
        )
    rows = [[_text(v) for v in row] for row in frame[columns].itertuples(index=False)]
    print(table(columns, rows))
    done = int((frame["status"] == "done").sum()) if len(frame) else 0
    print(f"{len(frame)} run(s), {done} done, {len(frame) - done} failed")
    return 0
