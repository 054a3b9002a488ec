"""Calibrate what the paper leaves open against the reproduction report, by a grid search.

A :class:`SearchSpec` (TOML, ``campaigns/paper-calibration.toml``) names the unknowns:

* ``[[shared]]`` grids of what both methods' runs share: ``servo`` (ideal, realistic), the
  sim backend's options (``compliance_margin``, ``compliance_slope``, ``compliance_punch``
  [DX-117 counts], ``hook_gap_m`` [m]; recorder.backends) and the controller parameters both
  controllers have (``start_ramp``);
* ``[proposed]`` and ``[previous]``: grids of one method's parameters (b1, b2; K3,
  balance_load).

A point is one shared setting with one variant of each method. The proposed rows of the report
depend only on the proposed run and the previous rows only on the previous run, so each run is
made once per shared setting and every pair of variants is scored from the two traces: the
grid costs the sum of the methods' variants, not their product. Each point is scored by
:func:`~asterisk_logs.analysis.paper_residuals.score`: rows passing for both methods together,
then the residuals' miss.

The runs go through the recorder (:func:`recorder.backends.record`, what ``asterisk record``
and a campaign task run) into a temporary log each, which :func:`trace_from_log` reads, in a
plain process pool: the campaign engine's axes (``asterisk_logs.campaign.spec.AXES``) have no
sim backend options, and its catalogue has one row per run where a point needs two.
"""

from __future__ import annotations

import dataclasses
import itertools
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from functools import partial
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from asterisk_logs.analysis.paper import paper_report
from asterisk_logs.analysis.paper_residuals import Residual, residuals, score
from asterisk_logs.analysis.paper_trace import METHODS, PaperTrace
from asterisk_logs.errors import AsteriskError, ParameterError
from asterisk_logs.tomlfile import read_toml

__all__ = ["Point", "SearchResult", "SearchSpec", "run_search", "spec_for"]

Settings = dict[str, str]
Grid = tuple[tuple[str, tuple[str, ...]], ...]
#: A run of the search: (method, shared setting, variant); (method, -1, 0) the defaults.
Key = tuple[str, int, int]
#: Names of a shared grid that are not controller parameters.
SERVO = "servo"


def _text(v: Any) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    return str(v)


def _grid(table: Any, where: str) -> Grid:
    if not isinstance(table, Mapping) or not table:
        raise ParameterError(f"{where} is not a table of NAME = [values]", "see docs/paper.md")
    out = []
    for name, values in table.items():
        vs = values if isinstance(values, list) else [values]
        if not vs or not all(isinstance(v, str | int | float | bool) for v in vs):
            raise ParameterError(f"{where}.{name} = {values!r}", "give a list of values")
        if len({_text(v) for v in vs}) != len(vs):
            raise ParameterError(f"{where}.{name} repeats a value", "give each value once")
        out.append((str(name), tuple(_text(v) for v in vs)))
    return tuple(out)


def _points(grid: Grid) -> list[Settings]:
    names = [n for n, _ in grid]
    return [
        dict(zip(names, combo, strict=True)) for combo in itertools.product(*(v for _, v in grid))
    ]


@dataclass(frozen=True)
class SearchSpec:
    """The unknowns searched (module docstring)."""

    shared: tuple[Grid, ...] = ((),)
    proposed: Grid = ()
    previous: Grid = ()

    @classmethod
    def from_toml(cls, path: str | Path) -> SearchSpec:
        """The spec of a TOML file."""
        p = Path(path)
        data = read_toml(p, ParameterError)
        return cls.from_dict(data)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SearchSpec:
        """The spec of a parsed TOML document: ``[[shared]]``, ``[proposed]``, ``[previous]``."""
        unknown = set(data) - {"shared", *METHODS}
        if unknown:
            raise ParameterError(
                f"unknown tables {sorted(unknown)} in the search spec",
                "use [[shared]], [proposed] and [previous]",
            )
        shared = data.get("shared", [{}])
        tables = shared if isinstance(shared, list) else [shared]
        grids = tuple(_grid(t, "shared") if t else () for t in tables)
        own = {m: _grid(data[m], m) if m in data else () for m in METHODS}
        return cls(grids or ((),), own["proposed"], own["previous"])

    def shared_points(self) -> list[Settings]:
        """Every shared setting, grid after grid."""
        return [p for g in self.shared for p in _points(g)]

    def variants(self, method: str) -> list[Settings]:
        """Every variant of one method's own parameters."""
        return _points(self.proposed if method == "proposed" else self.previous)


def spec_for(
    method: str, shared: Settings, own: Settings, geometry: str | None = None, **fields: Any
) -> Any:
    """The RunSpec of one method's paper-lift at a shared setting and a variant (validated:
    a name that is no sim option and no parameter of that controller is refused)."""
    from asterisk_logs.run import RunSpec  # noqa: PLC0415
    from recorder.backends import BACKEND_OPTIONS, check_options  # noqa: PLC0415

    options = {k: v for k, v in shared.items() if k in BACKEND_OPTIONS["sim"]}
    params = {k: v for k, v in shared.items() if k not in options and k != SERVO} | own
    try:
        spec = RunSpec(
            scenario="paper-lift",
            controller=method,
            overrides=tuple(params.items()),
            backend_options=tuple(options.items()),
            servo=shared.get(SERVO, "ideal"),
            geometry=geometry,
            **fields,
        )
        check_options(spec)
        spec.build()  # the controller refuses a name it lacks, or a bad value
    except AsteriskError as err:
        where = ", ".join(f"{k}={v}" for k, v in (shared | own).items()) or "defaults"
        raise ParameterError(f"{method} at {where}: {err.problem}", err.fix) from err
    return spec


def trace_of(spec_json: str, folder: str) -> PaperTrace:
    """Record one run (a RunSpec's JSON) into a temporary log in ``folder``, read its trace
    (its source: ``simulation``, the log being gone) and remove the log (the pool's task)."""
    from asterisk_logs.analysis.paper_trace import trace_from_log  # noqa: PLC0415
    from asterisk_logs.run import RunSpec  # noqa: PLC0415
    from recorder.backends import record  # noqa: PLC0415

    spec = RunSpec.from_json(spec_json)
    path = Path(folder) / f"{spec.content_hash()[:16]}.mcap"
    try:
        record(spec, path)
        return dataclasses.replace(trace_from_log(path), source="simulation")
    finally:
        path.unlink(missing_ok=True)


@dataclass(frozen=True)
class Point:
    """One point of the search: its settings, rows passed, miss, residuals and row verdicts."""

    shared: Settings
    proposed: Settings
    previous: Settings
    passed: int
    miss: float
    residuals: list[Residual]
    rows: dict[str, bool | None]

    def settings(self) -> str:
        """``name=value`` of every setting, ``method.name`` for one method's."""
        parts = [f"{k}={v}" for k, v in self.shared.items()]
        for m in METHODS:
            parts += [f"{m}.{k}={v}" for k, v in getattr(self, m).items()]
        return " ".join(parts) or "defaults"


@dataclass(frozen=True)
class SearchResult:
    """Every point scored, best first; the defaults' point; runs that failed; wall time."""

    points: list[Point]
    defaults: Point
    failed: list[str] = field(default_factory=list)
    runs: int = 0
    wall_s: float = 0.0

    def best(self, n: int = 5) -> list[Point]:
        """The ``n`` best points."""
        return self.points[:n]

    def never_passing(self) -> list[str]:
        """Rows that pass at no point of the search."""
        keys = list(self.defaults.rows)
        return [k for k in keys if not any(p.rows.get(k) for p in self.points)]


def _point(
    shared: Settings, prop: Settings, prev: Settings, traces: tuple[PaperTrace, PaperTrace]
) -> Point:
    report = paper_report(*traces)
    passed, m = score(report)
    rows = {r.key: r.passed for r in report.rows}
    return Point(shared, prop, prev, passed, m, residuals(report), rows)


def run_search(
    spec: SearchSpec,
    *,
    workers: int = 2,
    geometry: str | None = None,
    duration_s: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SearchResult:
    """Run every run of ``spec`` (and the defaults of both methods) and score every point.

    ``workers``: processes (1: in this process); ``duration_s``: a shorter run (tests);
    ``progress(done, total)`` after each run. Every run is validated before any runs.
    """
    fields = {} if duration_s is None else {"duration_s": duration_s}
    jobs: dict[Key, str] = {}
    shared = spec.shared_points()
    own = {m: spec.variants(m) for m in METHODS}
    for m in METHODS:
        jobs[(m, -1, 0)] = spec_for(m, {}, {}, geometry, **fields).to_json()
        for i, s in enumerate(shared):
            for j, v in enumerate(own[m]):
                jobs[(m, i, j)] = spec_for(m, s, v, geometry, **fields).to_json()
    t0 = time.perf_counter()
    traces, failed = _run_all(jobs, workers, progress)
    if ("proposed", -1, 0) not in traces or ("previous", -1, 0) not in traces:
        raise ParameterError("the defaults' runs failed: " + "; ".join(failed), "")
    defaults = _point({}, {}, {}, (traces["proposed", -1, 0], traces["previous", -1, 0]))
    points = []
    for i, s in enumerate(shared):
        for (a, pa), (b, pb) in itertools.product(
            enumerate(own["proposed"]), enumerate(own["previous"])
        ):
            one, other = traces.get(("proposed", i, a)), traces.get(("previous", i, b))
            if one is not None and other is not None:
                points.append(_point(s, pa, pb, (one, other)))
    points.sort(key=lambda p: (-p.passed, p.miss))
    return SearchResult(points, defaults, failed, len(jobs), time.perf_counter() - t0)


def _run_all(
    jobs: dict[Key, str], workers: int, progress: Callable[[int, int], None] | None
) -> tuple[dict[Key, PaperTrace], list[str]]:
    """Every job's trace (``workers`` processes, or this one), and the runs that failed."""
    traces: dict[Key, PaperTrace] = {}
    failed: list[str] = []
    with tempfile.TemporaryDirectory(prefix="paper-search-") as folder:
        if workers <= 1:
            for n, (key, text) in enumerate(jobs.items(), 1):
                _collect(key, text, partial(trace_of, text, folder), traces, failed)
                if progress:
                    progress(n, len(jobs))
            return traces, failed
        with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
            futures = {pool.submit(trace_of, t, folder): (k, t) for k, t in jobs.items()}
            for n, fut in enumerate(as_completed(futures), 1):
                key, text = futures[fut]
                _collect(key, text, fut.result, traces, failed)
                if progress:
                    progress(n, len(jobs))
    return traces, failed


def _collect(
    key: Key,
    text: str,
    get: Callable[[], PaperTrace],
    traces: dict[Key, PaperTrace],
    failed: list[str],
) -> None:
    try:
        traces[key] = get()
    except Exception as err:  # a run that cannot run is a result of the search, not its end
        first = (str(err).strip().splitlines() or [""])[0]
        failed.append(f"{text}: {type(err).__name__}: {first}")
        print(f"warning: a run failed ({type(err).__name__}: {first})", file=sys.stderr)
