"""The reproduction report's rows as residuals: how far ours is from the paper, in tolerances.

For every row of :func:`~asterisk_logs.analysis.paper.paper_report` that has a number,
:func:`residuals` gives the paper's value, ours, their difference in the row's unit and that
difference over the row's tolerance on the side ours lies (:class:`Residual`). The tolerances
are the report's (:data:`~asterisk_logs.analysis.paper.TOLERANCES`), so a row passes exactly
when its residual is within ±1. A one-sided criterion has no bound on its other side
(infinite tolerance there: residual 0). The paper's value of each row:

* magnitudes (mm), rises (mm): the paper's number, ± its tolerance;
* times (s): the centre of the window the report allows (6 s), ± half its width (1.25 s);
* ratios: the paper's ratio, the interval the two ±2.5 mm readings allow on either side;
* the 1, 3, 5-only span: 0.5 s, which the plot would show, at least 0.25 s below it;
* equal errors: a share of 1 (equal), at least 0.8; contact kept: 100 % of the ticks, at
  least 95 %; legs kept off and light contact: 0 % and 0 N, at most 5 % and 2.1 N (Mg/12);
  the premise: one stiffness (spread 1), at most 1.75.

A row that lists several legs or times reports the one farthest from the paper; a time that
never came, or a run that fell, is infinitely far.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from asterisk_logs.analysis import paper as pp
from asterisk_logs.analysis.paper import PaperReport, Row

__all__ = ["MISS_CAP", "Residual", "miss", "residuals", "score"]

INF = math.inf
#: A residual's square counts at most this much in :func:`miss` (a time that never came is
#: infinitely far; it should not outweigh every other row).
MISS_CAP = 100.0
_WINDOW = (pp.PAPER_SWITCH_S[0] - pp.PLOT_S, pp.PAPER_SWITCH_S[1] + pp.PLOT_S)
_CENTRE_S = 0.5 * (_WINDOW[0] + _WINDOW[1])
_HALF_S = 0.5 * (_WINDOW[1] - _WINDOW[0])


@dataclass(frozen=True)
class Residual:
    """One numeric row: ``paper`` and ``ours`` in ``unit``, ``delta`` = ours - paper,
    ``residual`` = delta / the tolerance on its side (``tol_below``, ``tol_above``; inf:
    unbounded); ``passed`` as the report's row (|residual| <= 1 unless the run fell)."""

    key: str
    unit: str
    paper: float
    ours: float
    tol_below: float
    tol_above: float
    passed: bool | None
    detail: str = ""

    @property
    def delta(self) -> float:
        """Ours minus the paper's, in the row's unit."""
        return self.ours - self.paper

    @property
    def residual(self) -> float:
        """``delta`` over the tolerance on its side (0 on an unbounded side)."""
        d = self.delta
        if math.isnan(d):
            return INF
        tol = self.tol_above if d >= 0 else self.tol_below
        if math.isinf(tol):
            return 0.0
        return d / tol


def _num(x: Any) -> float:
    return INF if x is None else float(x)


def _worst(
    values: Sequence[Any], paper: float, tol: float, names: Sequence[str]
) -> tuple[float, str]:
    """(value, name) of the entry farthest from ``paper`` (None counts as infinitely far)."""
    scored = [(abs(_num(v) - paper) / tol, _num(v), n) for v, n in zip(values, names, strict=True)]
    _, value, name = max(scored, key=lambda s: s[0])
    return value, name


def _ratio_bounds(key: str) -> tuple[float, float, float]:
    a = pp.PAPER["proposed_peak_E_mm"]
    b = pp.PAPER["previous_peak_ez_mm" if key == "ratio_peak_ez" else "previous_peak_E_mm"]
    lo, hi = (a - pp.PLOT_MM) / (b + pp.PLOT_MM), (a + pp.PLOT_MM) / (b - pp.PLOT_MM)
    return a / b, a / b - lo, hi - a / b


def _residual(row: Row, report: PaperReport) -> Residual | None:
    key, v, ok = row.key, row.value, row.passed
    mm, tol_mm = pp.PLOT_MM, pp.PLOT_MM
    if key.endswith(".rise"):
        tr = report.traces[row.method]
        ours = INF if tr.fell else _num(v)
        return Residual(key, "mm", pp.PAPER["rise_mm"], ours, pp.RISE_MM, pp.RISE_MM, ok)
    if key == "proposed.still_E":
        value, leg = _worst(v, pp.PAPER["still_E_mm"], mm, ("1", "2", "4", "5"))
        return Residual(key, "mm", pp.PAPER["still_E_mm"], value, mm, mm, ok, f"leg {leg}")
    if key == "proposed.legs_2_4_drop":
        value, leg = _worst(v, _CENTRE_S, _HALF_S, ("2", "4"))
        return Residual(key, "s", _CENTRE_S, value, _HALF_S, _HALF_S, ok, f"leg {leg}")
    if key == "proposed.leg_0_joins":
        return Residual(key, "s", _CENTRE_S, _num(v), _HALF_S, _HALF_S, ok)
    if key == "proposed.only_1_3_5":
        return Residual(key, "s", 2 * pp.PLOT_S, _num(v), pp.PLOT_S, INF, ok)
    peaks = {
        "proposed.peak_E": "proposed_peak_E_mm",
        "proposed.peak_E_lift": "proposed_peak_E_mm",
        "previous.peak_ez": "previous_peak_ez_mm",
        "previous.peak_E": "previous_peak_E_mm",
    }
    if key in peaks:
        return Residual(key, "mm", pp.PAPER[peaks[key]], _num(v), tol_mm, tol_mm, ok)
    if key in ("ratio_peak_ez", "ratio_peak_E"):
        paper, below, above = _ratio_bounds(key)
        return Residual(key, "1", paper, _num(v), below, above, ok)
    if key == "previous.equal_ez":
        return Residual(key, "1", 1.0, _num(v), 1.0 - pp.EQUAL_MIN, INF, ok)
    if key == "proposed.contact" and v is not None:
        least = min(range(len(v)), key=lambda i: v[i])
        return Residual(key, "1", 1.0, min(v), 1.0 - pp.CONTACT_MIN, INF, ok, f"leg {least}")
    if key == "previous.kept_off" and v is not None:
        value, leg = _worst(v, 0.0, pp.OFF_MAX, ("0", "2", "4"))
        return Residual(key, "1", 0.0, value, INF, pp.OFF_MAX, ok, f"leg {leg}")
    if key == "proposed.light" and v is not None:
        limit = pp.LIGHT_SHARE * report.traces["proposed"].weight_n / 3
        return Residual(key, "N", 0.0, _num(v), INF, limit, ok)
    if key.endswith(".premise") and v is not None:
        return Residual(key, "1", 1.0, _num(v), INF, pp.PREMISE_SPREAD_MAX - 1.0, ok)
    return None  # qualitative (which legs, which is largest) or not measured


def residuals(report: PaperReport) -> list[Residual]:
    """The residual of every numeric row of ``report``, in the report's order."""
    out = [_residual(r, report) for r in report.rows]
    return [r for r in out if r is not None]


def miss(res: Sequence[Residual]) -> float:
    """Sum of the squared residuals, each capped at :data:`MISS_CAP`: 0 is the paper's
    every number; a row at the edge of its tolerance adds 1."""
    return float(sum(min(r.residual**2, MISS_CAP) for r in res))


def score(report: PaperReport) -> tuple[int, float]:
    """(rows that pass, :func:`miss` of the numeric rows): more rows first, then less miss."""
    return sum(r.passed is True for r in report.rows), miss(residuals(report))
