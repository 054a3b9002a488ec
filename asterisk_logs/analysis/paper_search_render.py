"""The paper search (:mod:`.paper_search`) as Markdown and CSV: best points, residual tables."""

from __future__ import annotations

import csv
import io
import math

from asterisk_logs.analysis.paper_residuals import Residual
from asterisk_logs.analysis.paper_search import Point, SearchResult, SearchSpec

__all__ = ["points_csv", "search_markdown"]


def _num(x: float, unit: str) -> str:
    if math.isinf(x):
        return "never" if unit == "s" else "∞"
    if unit == "1":
        return f"{x:.2f}"
    return f"{x:.1f}" if unit != "s" else f"{x:.2f}"


def _r(x: float) -> str:
    return "∞" if math.isinf(x) else f"{x:+.2f}"


def _cell(res: Residual | None) -> str:
    if res is None:
        return "—"
    text = f"{_num(res.ours, res.unit)} ({_r(res.residual)})"
    return text if res.passed else f"**{text}**"


def _grid_text(spec: SearchSpec) -> list[str]:
    lines = []
    for g in spec.shared:
        lines.append(
            "- shared: " + ("; ".join(f"{n} ∈ {{{', '.join(v)}}}" for n, v in g) or "defaults")
        )
    for m in ("proposed", "previous"):
        grid = spec.proposed if m == "proposed" else spec.previous
        lines.append(
            f"- {m}: " + ("; ".join(f"{n} ∈ {{{', '.join(v)}}}" for n, v in grid) or "defaults")
        )
    return lines


def search_markdown(
    result: SearchResult, spec: SearchSpec, *, best: int = 3, level: int = 2
) -> str:
    """The search's report: grid, best points, their residuals, and every row's best."""
    h = "#" * level
    top = result.best(best)
    cols = [("defaults", result.defaults)] + [(f"#{i}", p) for i, p in enumerate(top, 1)]
    total_rows = len(result.defaults.rows)
    out = [
        f"{h} The search's best",
        "",
        f"{len(result.points)} points from {result.runs} paper-lift runs in "
        f"{result.wall_s:.0f} s; each point is scored by the rows passing for both methods "
        f"together (of {total_rows}), then by its miss (the sum of the numeric rows' squared "
        "residuals, each at most 100).",
        "",
        *_grid_text(spec),
    ]
    if result.failed:
        out += ["", f"{len(result.failed)} runs failed (their points are left out)."]
    out += ["", "| point | settings | rows passing | miss |", "|---|---|---|---|"]
    out += [f"| {name} | {p.settings()} | {p.passed} | {p.miss:.1f} |" for name, p in cols]
    out += [
        "",
        f"{h}# Residuals of the best points",
        "",
        "Ours (residual = (ours − paper) / the tolerance on that side; within ±1 passes, "
        "failures in bold). Units: mm, s, or 1 (shares, ratios).",
        "",
        "| row | unit | paper | " + " | ".join(name for name, _ in cols) + " |",
        "|---|---|---|" + "---|" * len(cols),
    ]
    for ref in result.defaults.residuals:
        cells = [_cell(_find(p, ref.key)) for _, p in cols]
        out.append(
            f"| {ref.key} | {ref.unit} | {_num(ref.paper, ref.unit)} | " + " | ".join(cells) + " |"
        )
    qualitative = [k for k in result.defaults.rows if _find(result.defaults, k) is None]
    for key in qualitative:
        cells = ["pass" if p.rows.get(key) else "**fail**" for _, p in cols]
        out.append(f"| {key} | — | — | " + " | ".join(cells) + " |")
    out += [
        "",
        f"{h}# Every row over the whole search",
        "",
        "| row | points where it passes | smallest \\|residual\\| |",
        "|---|---|---|",
    ]
    for key in result.defaults.rows:
        n = sum(bool(p.rows.get(key)) for p in result.points)
        rs = [abs(r.residual) for p in result.points if (r := _find(p, key)) is not None]
        out.append(
            f"| {key} | {n} of {len(result.points)} | {min(rs):.2f} |"
            if rs
            else f"| {key} | {n} of {len(result.points)} | — |"
        )
    never = result.never_passing()
    out += ["", "Rows that pass at no point: " + (", ".join(never) or "none") + "."]
    return "\n".join(out) + "\n"


def _find(p: Point, key: str) -> Residual | None:
    return next((r for r in p.residuals if r.key == key), None)


def points_csv(result: SearchResult) -> str:
    """One line per point, best first: settings, rows passing, miss, each row's residual."""
    keys = [r.key for r in result.defaults.residuals]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["rank", "settings", "passed", "miss", *(f"r:{k}" for k in keys)])
    rows = [("defaults", result.defaults)] + [(str(i), p) for i, p in enumerate(result.points, 1)]
    for rank, p in rows:
        res = {r.key: r.residual for r in p.residuals}
        w.writerow(
            [
                rank,
                p.settings(),
                p.passed,
                f"{p.miss:.3f}",
                *(f"{res.get(k, math.nan):.4g}" for k in keys),
            ]
        )
    return buf.getvalue()
