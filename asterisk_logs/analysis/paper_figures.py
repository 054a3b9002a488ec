"""Figures of the reproduction in the paper's styles: Fig. 9 (E_i, proposed) and Fig. 10 (e_z,
previous), each leg a numbered line over time, the paper's values drawn in.

Figures are built on :class:`matplotlib.figure.Figure` (no pyplot, no GUI backend), so they
render the same in a terminal, a test or CI.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from asterisk_logs.analysis.paper import PAPER, PAPER_SWITCH_S, PaperReport
from asterisk_logs.analysis.paper_trace import PaperTrace
from asterisk_logs.geometry import N_LEGS
from asterisk_logs.kinematics import FloatArray

__all__ = ["FIGURES", "fig9", "fig10", "write_figures"]

#: File name of each figure, by the method it shows.
FIGURES = {"proposed": "paper-fig9.png", "previous": "paper-fig10.png"}
#: Line style, grey and width per leg: the lower side legs 2, 4 dashed, leg 3 heavy.
_LINES = ("-", "-", "--", "-", "--", "-")
_GREYS = ("0.55", "0.3", "0.3", "0.0", "0.3", "0.3")
_WIDTH = (1.0, 1.0, 1.0, 1.4, 1.0, 1.0)
_DPI = 120


def _legs(ax: Axes, t: FloatArray, y: FloatArray) -> list[tuple[float, str]]:
    """One line per leg, numbered at its right end as the paper numbers its curves; legs whose
    curves coincide (the mirrored pairs 1, 5 and 2, 4 of a symmetric run) share one label.
    Returns (last value, label) of each curve for :func:`_label_ends`."""
    groups: list[list[int]] = []
    for leg in range(N_LEGS):
        for g in groups:
            if np.allclose(y[:, g[0]], y[:, leg], atol=0.05):
                g.append(leg)
                break
        else:
            groups.append([leg])
    ends = []
    for g in groups:
        leg = g[0]
        ax.plot(t, y[:, leg], _LINES[leg], color=_GREYS[leg], lw=_WIDTH[leg])
        ends.append((float(y[-1, leg]), ", ".join(map(str, g))))
    return ends


def _label_ends(ax: Axes, ends: list[tuple[float, str]]) -> None:
    """Write each curve's legs right of the axes at its last value, 5 % of the height apart."""
    lo, hi = ax.get_ylim()
    placed: list[float] = []
    for value, text in sorted(ends):
        frac = max([(value - lo) / (hi - lo), *(p + 0.05 for p in placed)])
        placed.append(frac)
        ax.text(1.01, frac, text, transform=ax.transAxes, fontsize=9, weight="bold",
                va="center")  # fmt: skip


def _phases(ax: Axes, tr: PaperTrace) -> None:
    t0, t1 = tr.lift_start * tr.period_s, tr.lift_end * tr.period_s
    for x in (t0, t1):
        ax.axvline(x, color="0.6", lw=0.8, ls=":")
    ax.text(t0, 0.98, " lift", transform=ax.get_xaxis_transform(), va="top", fontsize=8)
    ax.set_xlabel("time [s]")
    ax.set_xlim(0, tr.ticks * tr.period_s)
    ax.grid(True, lw=0.3, color="0.85")


def fig9(tr: PaperTrace) -> Figure:
    """Fig. 9: E_i = √(e_xi² + e_zi²) of each leg over time, the proposed method."""
    fig = Figure(figsize=(7.0, 3.6), dpi=_DPI)
    ax = fig.add_subplot()
    ends = _legs(ax, tr.time_s, tr.E * 1e3)
    ax.axhline(PAPER["proposed_peak_E_mm"], color="tab:red", lw=0.8, ls="--")
    ax.axhline(PAPER["still_E_mm"], color="tab:red", lw=0.8, ls=":")
    ax.text(0.2, PAPER["proposed_peak_E_mm"], "paper: peak about 20 mm", color="tab:red",
            va="bottom", fontsize=8)  # fmt: skip
    ax.text(0.2, PAPER["still_E_mm"], "paper: E1, 2, 4, 5 around 5 mm", color="tab:red",
            va="bottom", fontsize=8)  # fmt: skip
    ax.axvspan(*PAPER_SWITCH_S, color="tab:red", alpha=0.06, lw=0)
    _phases(ax, tr)
    ax.set_ylabel("E [mm]")
    ax.set_ylim(bottom=0)
    ax.set_title(f"Position error of each leg, proposed method ({tr.servo} servos)", fontsize=10)
    _label_ends(ax, ends)
    fig.tight_layout()
    return fig


def fig10(tr: PaperTrace) -> Figure:
    """Fig. 10: e_zi of each leg over time, the previous method (legs 1, 3, 5 support)."""
    fig = Figure(figsize=(7.0, 3.6), dpi=_DPI)
    ax = fig.add_subplot()
    ends = _legs(ax, tr.time_s, tr.e[..., 2] * 1e3)
    peak = PAPER["previous_peak_ez_mm"]
    for y in (peak, -peak):
        ax.axhline(y, color="tab:red", lw=0.8, ls="--")
    ax.text(0.2, -peak, "paper: |e_z| up to about 35 mm", color="tab:red", va="bottom",
            fontsize=8)  # fmt: skip
    _phases(ax, tr)
    ax.set_ylabel("e_z = p_dz - p_z [mm]")
    ax.set_title(f"z error of each leg, previous method ({tr.servo} servos)", fontsize=10)
    _label_ends(ax, ends)
    fig.tight_layout()
    return fig


def write_figures(report: PaperReport, out: Path) -> dict[str, Path]:
    """Write the figures of the methods in ``report`` to ``out``; their paths by method."""
    paths: dict[str, Path] = {}
    for method, draw in (("proposed", fig9), ("previous", fig10)):
        tr = report.traces.get(method)
        if tr is None:
            continue
        path = out / FIGURES[method]
        draw(tr).savefig(path, metadata={"Software": None})
        paths[method] = path
    return paths
