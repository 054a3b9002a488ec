"""What the paper reads off Fig. 9 and Fig. 10, measured on a :class:`PaperTrace`.

Each function computes one quantity of IV-C to IV-E from the arrays of a run; the report
(:mod:`.paper`) compares them with the paper's values. Lengths are returned in mm, times in s,
forces in N, as the report prints them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from asterisk_logs.analysis.paper_trace import PaperTrace
from asterisk_logs.geometry import N_LEGS
from asterisk_logs.kinematics import BoolArray, FloatArray

__all__ = [
    "ContactRow",
    "Peak",
    "PremiseRow",
    "contact_table",
    "equal_share",
    "first_change_s",
    "only_legs_span_s",
    "peak_error",
    "peak_ez",
    "premise",
    "still_errors_mm",
    "supporting_at",
]

#: Ticks a leg must support (and touch) for its stiffness to be fitted (:func:`premise`).
MIN_PREMISE_TICKS = 50


@dataclass(frozen=True)
class Peak:
    """The largest value of a signal: [mm], the tick and the leg it is on."""

    mm: float
    tick: int
    leg: int


def still_errors_mm(tr: PaperTrace) -> FloatArray:
    """E of each leg at the last still sample (IV-D: "at first 200 sampling times") [mm]."""
    t = min(tr.lift_start, tr.ticks) - 1
    return np.asarray(tr.E[max(t, 0)] * 1e3)


def supporting_at(tr: PaperTrace, tick: int) -> list[int]:
    """Legs with s_z > 0 on ``tick``."""
    return [int(i) for i in np.flatnonzero(tr.s_z[min(tick, tr.ticks - 1)] > 0)]


def first_change_s(tr: PaperTrace, leg: int, *, to_support: bool) -> float | None:
    """Time [s] of the first tick of the lift or after on which leg's s_z becomes > 0
    (``to_support``) or 0 (else) having been the other on the tick before; None if never."""
    on = tr.s_z[:, leg] > 0
    start = max(tr.lift_start, 1)
    for t in range(start, tr.ticks):
        if on[t] == to_support and on[t - 1] != to_support:
            return float(t * tr.period_s)
    return None


def _runs(mask: BoolArray) -> list[tuple[int, int]]:
    """(start, stop) of every run of True in ``mask``."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def only_legs_span_s(tr: PaperTrace, legs: tuple[int, ...], window_s: tuple[float, float]) -> float:
    """Longest time [s] inside ``window_s`` during which exactly ``legs`` have s_z > 0."""
    want = np.zeros(N_LEGS, dtype=bool)
    want[list(legs)] = True
    t = tr.time_s
    mask = np.all((tr.s_z > 0) == want, axis=1) & (t >= window_s[0]) & (t <= window_s[1])
    return max(((b - a) * tr.period_s for a, b in _runs(mask)), default=0.0)


def _ticks(tr: PaperTrace, ticks: slice | None) -> tuple[slice, int]:
    s = slice(0, tr.ticks) if ticks is None else ticks
    return s, int(s.start or 0)


def peak_error(tr: PaperTrace, ticks: slice | None = None, legs: tuple[int, ...] = ()) -> Peak:
    """Largest E = √(e_x² + e_z²) (Fig. 9) over ``ticks`` (default all) and ``legs`` (all)."""
    return _peak(tr, tr.E, ticks, legs)


def peak_ez(tr: PaperTrace, ticks: slice | None = None, legs: tuple[int, ...] = ()) -> Peak:
    """Largest |e_z| (Fig. 10) over ``ticks`` (default all) and ``legs`` (default all)."""
    return _peak(tr, np.abs(tr.e[..., 2]), ticks, legs)


def _peak(tr: PaperTrace, x: FloatArray, ticks: slice | None, legs: tuple[int, ...]) -> Peak:
    s, first = _ticks(tr, ticks)
    chosen = list(legs) if legs else list(range(N_LEGS))
    part = x[s][:, chosen]
    if part.size == 0:  # a run that ended before those ticks: nothing to compare
        return Peak(float("nan"), first, chosen[0])
    t, k = np.unravel_index(int(np.argmax(part)), part.shape)
    return Peak(float(part[t, k] * 1e3), first + int(t), chosen[int(k)])


def equal_share(tr: PaperTrace, legs: tuple[int, ...] = (1, 3, 5)) -> tuple[FloatArray, float]:
    """RMS e_z [mm] of ``legs`` over the lift, and the smallest over the largest (1: equal)."""
    ez = tr.e[tr.lift(), :, 2][:, list(legs)] * 1e3
    if ez.size == 0:
        return np.zeros(len(legs)), 0.0
    rms = np.sqrt(np.mean(ez * ez, axis=0))
    return rms, float(rms.min() / rms.max()) if rms.max() > 0 else 0.0


@dataclass(frozen=True)
class ContactRow:
    """Simulator truth for one leg over a run.

    ``touching``: share of ticks the hook touches a rung; ``free_ticks``: ticks with s_z = 0;
    ``free_touching``: share of those it touches a rung (None without such ticks);
    ``free_force_p95_n``: 95th percentile of its force on those ticks it touches [N];
    ``peak_force_n`` and ``peak_tick``: its largest force over the run.
    """

    leg: int
    touching: float
    free_ticks: int
    free_touching: float | None
    free_force_p95_n: float | None
    peak_force_n: float
    peak_tick: int


def contact_table(tr: PaperTrace) -> list[ContactRow] | None:
    """Per leg: how much of the run it touched a rung, and how hard (None without truth)."""
    if tr.touching is None or tr.force_n is None:
        return None
    force = np.linalg.norm(tr.force_n, axis=-1)
    rows = []
    for leg in range(N_LEGS):
        touch = tr.touching[:, leg]
        free = tr.s_z[:, leg] <= 0
        on = free & touch
        rows.append(
            ContactRow(
                leg=leg,
                touching=float(touch.mean()),
                free_ticks=int(free.sum()),
                free_touching=float(on.sum() / free.sum()) if free.any() else None,
                free_force_p95_n=float(np.percentile(force[on, leg], 95)) if on.any() else None,
                peak_force_n=float(force[:, leg].max()),
                peak_tick=int(np.argmax(force[:, leg])),
            )
        )
    return rows


@dataclass(frozen=True)
class PremiseRow:
    """One leg's fit of |F| = k·E over the ticks it supports and touches a rung.

    ``k_n_per_mm`` None when the leg supported on fewer than :data:`MIN_PREMISE_TICKS`.
    ``r2`` of that leg's own line; ``ticks`` fitted.
    """

    leg: int
    ticks: int
    k_n_per_mm: float | None
    r2: float | None


def _fit(x: FloatArray, y: FloatArray) -> tuple[float, float | None]:
    """Least-squares slope through the origin of y on x, and its R² (None: y constant)."""
    k = float(x @ y / (x @ x))
    var = float(np.sum((y - y.mean()) ** 2))
    return k, (1.0 - float(np.sum((y - k * x) ** 2)) / var) if var > 0 else None


def premise(tr: PaperTrace) -> tuple[list[PremiseRow], float | None, float | None] | None:
    """The paper's premise (IV-B): with the same compliance, the same position error means the
    same force. Per leg, the stiffness k [N/mm] of |F| = k·E fitted over the ticks it supports
    (s_z > 0) and touches a rung; then the spread max k / min k over the fitted legs (1: the
    premise holds) and the RMS error of one k for all of them relative to the RMS force.
    None without truth."""
    if tr.touching is None or tr.force_n is None:
        return None
    force = np.linalg.norm(tr.force_n, axis=-1)
    E_mm = tr.E * 1e3
    rows = []
    xs, ys = [], []
    for leg in range(N_LEGS):
        on = tr.touching[:, leg] & (tr.s_z[:, leg] > 0) & (E_mm[:, leg] > 0)
        n = int(on.sum())
        if n < MIN_PREMISE_TICKS:
            rows.append(PremiseRow(leg, n, None, None))
            continue
        x, y = E_mm[on, leg], force[on, leg]
        k, r2 = _fit(x, y)
        rows.append(PremiseRow(leg, n, k, r2))
        xs.append(x)
        ys.append(y)
    ks = [r.k_n_per_mm for r in rows if r.k_n_per_mm is not None]
    if len(ks) < 2:
        return rows, None, None
    spread = max(ks) / min(ks) if min(ks) > 0 else float("inf")
    x, y = np.concatenate(xs), np.concatenate(ys)
    k, _ = _fit(x, y)
    relative = float(np.sqrt(np.mean((k * x - y) ** 2) / np.mean(y * y)))
    return rows, spread, relative
