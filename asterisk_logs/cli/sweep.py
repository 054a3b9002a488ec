"""``asterisk sweep``: run a campaign (a grid of runs, or logs × controller variants) on Dask."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from asterisk_logs.cli.common import print_json, verb_parser
from asterisk_logs.cli.progress import wanted
from asterisk_logs.errors import ParameterError

__all__ = ["register"]

#: Exit code of a campaign that ran with a run failed, or (--check) a log that diverged.
EXIT_FAILED = 1


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``sweep`` verb."""
    p = verb_parser(
        sub,
        "sweep",
        "run a campaign: every run of a grid (or a list), or logs replayed through controller "
        "variants, as Dask tasks; writes DIR/runs.parquet, DIR/runs/*.mcap, DIR/spec.toml; "
        "run again to do only what is missing or failed. Exit 0: every run done; 1: a run "
        "failed (the others ran) or, with --check, a log diverged; 2: bad input",
        "asterisk sweep campaigns/gains.toml --out gains --workers 2\n"
        "  asterisk sweep --scenario paper-lift --grid controller=proposed,previous "
        "--grid K1z=0.05,0.1 --out DIR\n"
        "  asterisk sweep --replay refs/ --check --out regression",
    )
    p.add_argument("spec", nargs="?", metavar="SPEC.toml", help="the campaign (docs/campaigns.md)")
    p.add_argument("--out", required=True, metavar="DIR", help="the campaign folder")
    p.add_argument(
        "--workers", type=int, metavar="N", help="local workers, one thread each (default: cores)"
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDR",
        help="run on an existing Dask cluster (tcp://host:8786) instead of a local one",
    )
    p.add_argument(
        "--force", action="store_true", help="run another spec in a folder that holds a campaign"
    )
    inline = p.add_argument_group("inline campaign (instead of SPEC.toml)")
    inline.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=V1,V2",
        help="one axis: controller, scenario, l [mm], seed, realistic, servo, rungs, duration, "
        "or a controller or gait parameter; repeatable (every combination runs)",
    )
    inline.add_argument("--scenario", help="hold, paper-lift (default) or climb")
    inline.add_argument("--controller", help="proposed (default), previous, module:Class, ...")
    inline.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a controller or gait parameter every run has (SI units), repeatable",
    )
    inline.add_argument("--duration", type=float, metavar="S", help="length of each run [s]")
    inline.add_argument("--rungs", type=int, metavar="N", help="climb: rungs to climb")
    inline.add_argument("--l", type=float, metavar="MM", help="rung spacing [mm]")
    inline.add_argument("--realistic", action="store_true", help="realistic servo law")
    inline.add_argument(
        "--replay",
        nargs="+",
        metavar="LOG_OR_DIR",
        help="replay these logs (or folders of them) through each grid point",
    )
    inline.add_argument(
        "--replay-mode", choices=("free", "forced"), default=None, help="replay mode (free)"
    )
    inline.add_argument(
        "--tolerance", type=float, help="replay: |Δ| counted as a divergence (default 1e-9)"
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="replay campaigns: exit 1 when a log diverges beyond the tolerance (for CI)",
    )
    p.add_argument("--json", action="store_true", help="print the campaign's rows as JSON")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (stderr)")
    p.set_defaults(func=run)


def _inline_given(args: argparse.Namespace) -> list[str]:
    names = ["grid", "scenario", "controller", "set", "duration", "rungs", "l", "replay"]
    given = [f"--{n}" for n in names if getattr(args, n)]
    for name in ("replay_mode", "tolerance"):
        if getattr(args, name) is not None:
            given.append(f"--{name.replace('_', '-')}")
    return given + (["--realistic"] if args.realistic else [])


def _inline_base(args: argparse.Namespace) -> dict[str, Any]:
    """The settings every run of an inline campaign has (refusing a run's options in a
    replay campaign and a replay's in a run campaign)."""
    base: dict[str, Any] = {}
    if args.replay:
        for name in ("scenario", "duration", "rungs", "l", "realistic"):
            if getattr(args, name):
                raise ParameterError(
                    f"--{name} with --replay", "a replay takes the log's run: drop it"
                )
    else:
        if args.replay_mode or args.tolerance is not None:
            raise ParameterError("--replay-mode/--tolerance without --replay", "add --replay")
        for name in ("scenario", "duration", "rungs", "l"):
            value = getattr(args, name)
            if value is not None:
                base[name] = value
        if args.realistic:
            base["realistic"] = True
    return base


def build_spec(args: argparse.Namespace) -> Any:
    """The campaign of the arguments: SPEC.toml, or the inline options."""
    from asterisk_logs.campaign.spec import CampaignSpec, grid_from_items  # noqa: PLC0415
    from asterisk_logs.controllers import parse_overrides  # noqa: PLC0415

    if args.spec is not None:
        given = _inline_given(args)
        if given:
            raise ParameterError(
                f"{args.spec} and {', '.join(given)}",
                "give the campaign as SPEC.toml or as options, not both",
            )
        return CampaignSpec.from_toml(args.spec)
    base = _inline_base(args)
    if args.controller:
        base["controller"] = args.controller
    base |= parse_overrides(args.set)
    grid = grid_from_items(args.grid)
    for name, _ in grid:
        if name in base:
            raise ParameterError(f"{name} both fixed and a --grid axis", "give it once")
    return CampaignSpec(
        mode="replay" if args.replay else "run",
        base=tuple(base.items()),
        grid=grid,
        logs=tuple(args.replay or ()),
        replay_mode=args.replay_mode or "free",
        tolerance=1e-9 if args.tolerance is None else args.tolerance,
        root=str(Path.cwd()),
    )


class _Bar:
    """The campaign's progress on stderr: a bar (done, failed, remaining, ETA) on a terminal,
    the dashboard's address always."""

    def __init__(self, show: bool) -> None:
        self.show = show
        self.bar: Any = None
        self.done = self.failed = self.total = 0

    def start(self, total: int, skipped: int, dashboard: str | None) -> None:
        self.total = total
        already = f", {skipped} already done" if skipped else ""
        print(f"campaign: {total} run(s) to do{already}", file=sys.stderr)
        if total:
            where = dashboard or "none (install bokeh to have the Dask dashboard)"
            print(f"dashboard: {where}", file=sys.stderr)
        if self.show and total:
            from tqdm import tqdm  # noqa: PLC0415

            self.bar = tqdm(total=total, unit="run", desc="campaign", file=sys.stderr)

    def finished(self, row: dict[str, Any]) -> None:
        if row.get("status") == "done":
            self.done += 1
        else:
            self.failed += 1
        if self.bar is not None:
            left = self.total - self.done - self.failed
            self.bar.set_postfix_str(
                f"done {self.done}, failed {self.failed}, remaining {left}", refresh=False
            )
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk sweep``."""
    from asterisk_logs.campaign import Progress, run_campaign  # noqa: PLC0415
    from asterisk_logs.campaign.compare import divergences, regression_lines  # noqa: PLC0415

    if args.workers is not None and args.scheduler is not None:
        raise ParameterError("--workers with --scheduler", "the cluster has its own workers")
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers {args.workers}", "give 1 or more")
    if args.spec is None and not (args.grid or args.replay or args.set):
        raise ParameterError("no campaign given", "give SPEC.toml, --grid NAME=V1,V2 or --replay")
    spec = build_spec(args)
    if args.check and spec.mode != "replay":
        raise ParameterError("--check with a run campaign", "--check guards replay campaigns")
    bar = _Bar(wanted(args.no_progress))

    class Tell(Progress):
        def start(self, total: int, skipped: int, dashboard: str | None) -> None:
            bar.start(total, skipped, dashboard)

        def finished(self, row: dict[str, Any]) -> None:
            bar.finished(row)

        def close(self) -> None:
            bar.close()

    t0 = time.perf_counter()
    result = run_campaign(
        spec,
        Path(args.out),
        workers=args.workers,
        scheduler=args.scheduler,
        force=args.force,
        progress=Tell(),
    )
    wall = time.perf_counter() - t0
    frame = result.runs
    failed = frame[frame["status"] != "done"]
    if args.json:
        print_json(
            {
                "folder": str(result.folder),
                "runs": len(frame),
                "ran": result.ran,
                "failed": len(failed),
                "skipped": result.skipped,
                "wall_s": round(wall, 3),
                "rows": frame.astype(object).where(frame.notna(), None).to_dict("records"),
            }
        )
    else:
        print(
            f"{result.folder}: {len(frame)} run(s), {result.ran} ran now ({result.failed} "
            f"failed), {result.skipped} already done, in {wall:.1f} s; catalogue "
            f"{result.folder / 'runs.parquet'} (asterisk runs {result.folder})"
        )
        if spec.mode == "replay":
            print("\n".join(regression_lines(frame)))
    points = len(spec.points()) * (len(spec.log_files()) if spec.mode == "replay" else 1)
    if len(frame) < points:
        print(
            f"note: {points} combinations are {len(frame)} runs: a parameter that only some "
            "controllers have varies only their runs, and a run given twice runs once",
            file=sys.stderr,
        )
    for _, row in failed.iterrows():
        print(f"failed: run {row['run_id']}: {row['error']}", file=sys.stderr)
    if args.check and len(divergences(frame)):
        print(
            f"check: {len(divergences(frame))} replay(s) diverged beyond the tolerance "
            f"(exit {EXIT_FAILED})",
            file=sys.stderr,
        )
        return EXIT_FAILED
    return EXIT_FAILED if len(failed) else 0
