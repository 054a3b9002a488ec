"""``asterisk paper``: the paper's experiments IV-D and IV-E, run and compared with the paper."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from asterisk_logs.analysis.paper import TOLERANCES, PaperReport, paper_report
from asterisk_logs.analysis.paper_render import RESULT, markdown
from asterisk_logs.analysis.paper_trace import (
    METHODS,
    PaperTrace,
    open_paper_log,
    trace_from_log,
)
from asterisk_logs.cli.common import (
    add_geometry_option,
    add_set_option,
    check_output,
    model_from_args,
    print_json,
    sim_options,
    table,
    verb_parser,
)
from asterisk_logs.errors import ParameterError
from asterisk_logs.geometry import RobotModel

__all__ = ["EXIT_FAILED_ROWS", "register", "run", "simulate_traces"]

#: Exit code of ``--check`` when a row is outside its tolerance.
EXIT_FAILED_ROWS = 1


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``paper`` verb."""
    p = verb_parser(
        sub,
        "paper",
        "run the paper's experiments (IV-D proposed, IV-E previous) in the simulator, or read "
        "their logs, and compare every reported value with the paper's; writes only --out",
        "asterisk paper --out paper-report\n"
        "  asterisk paper --log proposed.mcap --log previous.mcap --check",
    )
    p.add_argument(
        "--log",
        action="append",
        default=[],
        metavar="FILE.mcap",
        help="report on a recorded paper-lift log instead of a fresh run (one per method: "
        "asterisk record --scenario paper-lift --controller proposed|previous)",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        help="write DIR/report.md, DIR/report.json and the figures DIR/paper-fig9.png, "
        "DIR/paper-fig10.png (refuses a DIR that is not empty without --force)",
    )
    p.add_argument("--force", action="store_true", help="let --out write into a non-empty DIR")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument(
        "--markdown",
        action="store_true",
        help="print the report as Markdown, a section of a document (docs/paper.md)",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help=f"exit {EXIT_FAILED_ROWS} when a row is outside its tolerance (for CI)",
    )
    p.add_argument(
        "--realistic",
        action="store_true",
        help="fresh runs: servo dead band, 0.29 deg encoder counts and gear friction",
    )
    p.add_argument(
        "--sim",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="fresh runs: a sim backend option (compliance_margin, compliance_slope, "
        "compliance_punch [counts], hook_gap_m [m]); the runs then go through the recorder",
    )
    p.add_argument(
        "--calibrate",
        metavar="SPEC.toml",
        help="search the unknowns a spec lists (campaigns/paper-calibration.toml) and print "
        "the best points and their residuals; with --out DIR: DIR/calibration.md, points.csv",
    )
    p.add_argument(
        "--workers", type=int, default=2, help="--calibrate: processes (default 2; 1: in this one)"
    )
    add_set_option(p)
    add_geometry_option(p)
    p.set_defaults(func=run)


def _overrides(items: list[str], model: RobotModel) -> dict[str, dict[str, str]]:
    """``--set`` per method: ``NAME=V`` goes to each controller with NAME, ``method.NAME=V``
    to that one; a name no controller has is refused."""
    from asterisk_logs.controllers import make_controller, parse_overrides  # noqa: PLC0415

    names = {
        m: {d["name"] for d in make_controller(m, model, {}).params.describe()} for m in METHODS
    }
    out: dict[str, dict[str, str]] = {m: {} for m in METHODS}
    for name, value in parse_overrides(items).items():
        method, dot, pname = name.rpartition(".")
        if dot and method not in METHODS:
            raise ParameterError(
                f"--set {name}={value}: no method {method!r}", "prefix proposed. or previous."
            )
        targets = [method] if dot else [m for m in METHODS if pname in names[m]]
        if not targets or any(pname not in names[m] for m in targets):
            known = ", ".join(sorted(names["proposed"] | names["previous"]))
            raise ParameterError(f"--set {name}: no such controller parameter", f"one of {known}")
        for m in targets:
            out[m][pname] = value
    for m in METHODS:
        make_controller(m, model, out[m])  # refuse a bad value before any run
    return out


def simulate_traces(
    model: RobotModel,
    overrides: dict[str, dict[str, str]] | None = None,
    *,
    realistic: bool = False,
) -> dict[str, PaperTrace]:
    """Run the paper-lift of both methods in the simulator (``asterisk sim paper-lift``)."""
    from asterisk_logs.analysis.paper_trace import trace_from_sim  # noqa: PLC0415
    from asterisk_logs.controllers import make_controller  # noqa: PLC0415
    from asterisk_logs.scenarios import prepare  # noqa: PLC0415
    from sim.experiment import simulate  # noqa: PLC0415 (MuJoCo loads only here)

    traces = {}
    for method in METHODS:
        ctl = make_controller(method, model, (overrides or {}).get(method, {}))
        scenario, runner = prepare("paper-lift", ctl, model.ladder.rung_spacing_m)
        traces[method] = trace_from_sim(simulate(model, runner, scenario, realistic=realistic))
    return traces


def _from_logs(paths: list[str]) -> dict[str, PaperTrace]:
    if len(paths) > len(METHODS):
        raise ParameterError(
            f"{len(paths)} --log files", "give at most one log per method (proposed, previous)"
        )
    opened: dict[str, tuple[Any, str]] = {}
    for path in paths:  # every log checked before any is read in full
        log, method = open_paper_log(path)
        if method in opened:
            raise ParameterError(
                f"--log {path} and --log {opened[method][1]} both ran {method}",
                "give one log of each method",
            )
        opened[method] = (log, path)
    return {method: trace_from_log(log) for method, (log, _) in opened.items()}


def _check_args(args: argparse.Namespace) -> None:
    if args.log and (args.set or args.realistic or args.geometry or args.sim):
        raise ParameterError(
            "--log with --set, --realistic, --sim or --geometry",
            "a log keeps the parameters, servos and geometry it ran with: drop those options",
        )
    if args.calibrate is not None:
        given = [o for o, v in (("--log", args.log), ("--set", args.set), ("--sim", args.sim),
                                ("--realistic", args.realistic), ("--check", args.check),
                                ("--json", args.json)) if v]  # fmt: skip
        if given:
            raise ParameterError(
                f"--calibrate with {', '.join(given)}",
                "the spec lists every setting the search runs: put them there",
            )
        if args.workers < 1:
            raise ParameterError(f"--workers {args.workers}", "give 1 or more")
    if args.json and args.markdown:
        raise ParameterError("--json with --markdown", "choose one output format")
    if args.out is not None:
        check_output(Path(args.out), args.force, "--out", folder=True)


def _text(report: PaperReport) -> str:
    rows = [[r.key, r.paper, r.ours, RESULT[r.passed].strip("*").upper()] for r in report.rows]
    d = report.to_dict()
    lines = [
        "The paper's experiments (IV-D proposed, IV-E previous) against "
        + ", ".join(f"{m}: {t.source} ({t.servo} servos)" for m, t in report.traces.items()),
        table(["row", "paper", "ours", "result"], rows),
        f"{d['passed']} pass, {d['failed']} fail, {d['not_measured']} not measured",
        "tolerances:",
        *(f"  {k}: {v}" for k, v in TOLERANCES.items()),
        "(each row's claim and tolerance, the contact, force-proxy and premise tables: "
        "--markdown or --out DIR)",
    ]
    return "\n".join(lines)


def _write(report: PaperReport, out: Path) -> None:
    from asterisk_logs.analysis.paper_figures import write_figures  # noqa: PLC0415

    out.mkdir(exist_ok=True)
    figures = write_figures(report, out)
    (out / "report.md").write_text(markdown(report, {m: p.name for m, p in figures.items()}))
    (out / "report.json").write_text(json.dumps(_json_ready(report.to_dict()), indent=2) + "\n")
    names = ", ".join(p.name for p in (out / "report.md", out / "report.json", *figures.values()))
    print(f"wrote {out}: {names}", file=sys.stderr)


def _json_ready(obj: Any) -> Any:
    """NaN and inf as null, as print_json writes them."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_ready(v) for v in obj]
    return obj


def recorded_traces(
    overrides: dict[str, dict[str, str]], shared: dict[str, str], geometry: str | None
) -> dict[str, PaperTrace]:
    """Both methods' paper-lifts through the recorder (sim backend options in ``shared``),
    every run validated before the first."""
    import tempfile  # noqa: PLC0415

    from asterisk_logs.analysis.paper_search import spec_for, trace_of  # noqa: PLC0415

    specs = {m: spec_for(m, shared, overrides.get(m, {}), geometry) for m in METHODS}
    with tempfile.TemporaryDirectory(prefix="asterisk-paper-") as folder:
        return {m: trace_of(spec.to_json(), folder) for m, spec in specs.items()}


def _calibrate(args: argparse.Namespace) -> int:
    from asterisk_logs.analysis.paper_search import SearchSpec, run_search  # noqa: PLC0415
    from asterisk_logs.analysis.paper_search_render import (  # noqa: PLC0415
        points_csv,
        search_markdown,
    )

    spec = SearchSpec.from_toml(args.calibrate)

    def tell(done: int, total: int) -> None:
        if done % 10 == 0 or done == total:
            print(f"{done}/{total} runs", file=sys.stderr)

    result = run_search(spec, workers=args.workers, geometry=args.geometry, progress=tell)
    text = search_markdown(result, spec, level=3)
    if args.out is not None:
        out = Path(args.out)
        out.mkdir(exist_ok=True)
        (out / "calibration.md").write_text(text)
        (out / "points.csv").write_text(points_csv(result))
        print(f"wrote {out}: calibration.md, points.csv", file=sys.stderr)
    print(text, end="")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``asterisk paper``."""
    _check_args(args)
    if args.calibrate is not None:
        return _calibrate(args)
    if args.log:
        traces = _from_logs(args.log)
    elif args.sim:
        model = model_from_args(args)
        shared = sim_options(args.sim) | ({"servo": "realistic"} if args.realistic else {})
        traces = recorded_traces(_overrides(args.set, model), shared, args.geometry)
    else:
        model = model_from_args(args)
        traces = simulate_traces(model, _overrides(args.set, model), realistic=args.realistic)
    report = paper_report(traces.get("proposed"), traces.get("previous"))
    if args.out is not None:
        _write(report, Path(args.out))
    if args.json:
        print_json(report.to_dict())
    elif args.markdown:
        print(markdown(report, level=2), end="")
    else:
        print(_text(report))
    return EXIT_FAILED_ROWS if args.check and report.failed else 0
