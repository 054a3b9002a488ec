"""Comparisons across a catalogue's runs: a replay campaign's regression verdicts, and plots.

:func:`regressions` reads a replay campaign's rows: per log and controller variant,
identical, or the first divergent tick and the signal that diverged there, and the largest
|Δ| of each signal. :func:`plot_metric` draws one metric against one parameter, one line per
value of another (a robustness map of spacing × controller, a gain sweep's curves).
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from asterisk_logs.campaign.catalogue import missing
from asterisk_logs.campaign.errors import CampaignError

__all__ = ["divergences", "plot_metric", "regression_lines", "regressions"]

#: The controller state's signals that are lengths [m] (the others are angles or flags).
LENGTH_SIGNALS = ("p", "p_d", "e", "E", "p_ave", "e_zsum", "z_ref", "f_m")
#: The columns a regression verdict shows (first the run's, then the comparison's).
VERDICT_COLUMNS = (
    "run_id",
    "log_name",
    "controller_used",
    "status",
    "identical",
    "first_divergence_tick",
    "first_divergent_signal",
)


def regressions(frame: pd.DataFrame) -> pd.DataFrame:
    """The replay rows of a catalogue with their verdict (``verdict``: identical, diverges,
    failed) and ``largest_signal``/``largest_abs_mm``: the length signal with the largest
    |Δ| and that |Δ| [mm] (every signal's own is in its ``max_abs_<signal>`` column, SI)."""
    if "kind" not in frame.columns or not (frame["kind"] == "replay").any():
        raise CampaignError("the catalogue has no replay runs", "run a replay campaign first")
    rows = frame[frame["kind"] == "replay"].copy()

    def verdict(row: pd.Series) -> str:
        if row["status"] != "done":
            return "failed"
        return "diverges" if bool(row["diverged"]) else "identical"

    rows["verdict"] = rows.apply(verdict, axis=1)
    lengths = [f"max_abs_{n}" for n in LENGTH_SIGNALS if f"max_abs_{n}" in rows.columns]
    if lengths:
        filled = rows[lengths].astype(float).fillna(-math.inf)
        rows["largest_signal"] = filled.idxmax(axis=1).str.removeprefix("max_abs_")
        rows["largest_abs_mm"] = rows[lengths].astype(float).max(axis=1) * 1e3
    return rows.reset_index(drop=True)


def divergences(frame: pd.DataFrame) -> pd.DataFrame:
    """The replay rows that failed or diverged beyond their tolerance (``--check``)."""
    rows = regressions(frame)
    return rows[rows["verdict"] != "identical"].reset_index(drop=True)


def regression_lines(frame: pd.DataFrame) -> list[str]:
    """One line per replay: the log, the controller, identical / first divergent tick and
    the largest deviation (``asterisk sweep --replay`` prints these)."""
    out = []
    for _, row in regressions(frame).iterrows():
        controller = row.get("controller_used") or row.get("controller")
        name = f"{row.get('log_name')} through {controller}"
        over = _overrides(row)
        if over:
            name += f" ({over})"
        if row["verdict"] == "failed":
            out.append(f"{name}: FAILED: {row['error']}")
        elif row["verdict"] == "identical":
            out.append(f"{name}: identical, bit for bit")
        else:
            out.append(
                f"{name}: diverges at tick {int(row['first_divergence_tick'])} "
                f"({row['first_divergent_signal']}); largest |Δ| of a length "
                f"{row['largest_abs_mm']:.3g} mm ({row['largest_signal']})"
            )
    return out


def _overrides(row: pd.Series) -> str:
    text = row.get("overrides")
    return "" if text is None or missing(text) else str(text)


def _column(frame: pd.DataFrame, name: str, what: str) -> None:
    if name not in frame.columns:
        raise CampaignError(
            f"{what} {name!r} is not a column of the catalogue",
            f"choose one of {', '.join(map(str, frame.columns))}",
        )


def plot_metric(
    frame: pd.DataFrame,
    metric: str,
    x: str,
    by: str | None,
    out: str | Path,
    *,
    title: str | None = None,
) -> Path:
    """Plot ``metric`` against ``x``, one line per value of ``by``, into a PNG (done runs)."""
    for name, what in ((metric, "--plot"), (x, "--x"), (by, "--by")):
        if name is not None:
            _column(frame, name, what)
    rows = frame[frame["status"] == "done"] if "status" in frame.columns else frame
    if not pd.api.types.is_numeric_dtype(rows[metric]) or pd.api.types.is_bool_dtype(rows[metric]):
        try:
            values = rows[metric].astype(float)
        except (TypeError, ValueError) as err:
            raise CampaignError(
                f"--plot {metric} is not a number", "plot a numeric metric"
            ) from err
        rows = rows.assign(**{metric: values})
    if rows.empty:
        raise CampaignError("no done run to plot", "run the campaign (asterisk sweep) first")
    import matplotlib as mpl  # noqa: PLC0415

    mpl.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, ax = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    groups = [(None, rows)] if by is None else list(rows.groupby(by, dropna=False, sort=True))
    for i, (key, group) in enumerate(groups):
        g = group.sort_values(x)
        label = None if by is None else f"{by} = {key[0] if isinstance(key, tuple) else key}"
        if g[x].isna().all():  # runs without that parameter (another controller's): a level
            for value in g[metric].dropna().unique():
                ax.axhline(
                    float(value), color=f"C{i}", ls="--", lw=1, label=f"{label or metric} (no {x})"
                )
            continue
        ax.plot(
            g[x].astype(str) if g[x].dtype == object else g[x],
            g[metric],
            "o-",
            color=f"C{i}",
            label=label,
        )
    ax.set_xlabel(x)
    ax.set_ylabel(metric)
    ax.grid(True, alpha=0.3)
    if title:
        ax.set_title(title)
    if by is not None:
        ax.legend()
    path = Path(out)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
