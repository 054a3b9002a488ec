"""The reproduction report as Markdown: the rows, the tolerances, and the per-leg tables of
contact, force proxy and the force premise behind them."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from asterisk_logs.analysis.paper import PaperReport, Row
from asterisk_logs.geometry import N_LEGS

__all__ = ["RESULT", "markdown", "markdown_table"]

#: How a row's verdict prints.
RESULT = {True: "pass", False: "**FAIL**", None: "—"}


def _cell(value: Any) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        return f"{value:.2f}"
    return str(value).replace("|", "\\|")


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A GitHub Markdown table (pipes inside cells escaped)."""
    lines = ["| " + " | ".join(map(_cell, headers)) + " |"]
    lines.append("|" + "---|" * len(headers))
    lines += ["| " + " | ".join(_cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def rows_table(rows: Sequence[Row]) -> str:
    """The claims table: one line per row."""
    return markdown_table(
        ["method", "section", "claim", "paper's value", "ours", "tolerance", "result"],
        [
            [r.method, r.section, r.claim, r.paper, r.ours, r.tolerance, RESULT[r.passed]]
            for r in rows
        ],
    )


def _legs_header() -> list[str]:
    return ["", *(f"leg {i}" for i in range(N_LEGS))]


def _contact(report: PaperReport) -> list[str]:
    out = []
    for method, table in report.contact.items():
        if table is None:
            continue
        pct: list[list[Any]] = [
            ["touching a rung [% of ticks]", *(f"{c.touching:.0%}" for c in table)],
            ["ticks with s_z = 0", *(c.free_ticks for c in table)],
            [
                "touching while s_z = 0 [%]",
                *("—" if c.free_touching is None else f"{c.free_touching:.0%}" for c in table),
            ],
            ["force while s_z = 0, p95 [N]", *(c.free_force_p95_n for c in table)],
            ["peak force [N]", *(c.peak_force_n for c in table)],
            [
                "at [s]",
                *(c.peak_tick * report.traces[method].period_s for c in table),
            ],
        ]
        out += [f"**{method}** (simulator truth)", "", markdown_table(_legs_header(), pct), ""]
    return out


def _proxy(report: PaperReport) -> list[str]:
    names = (
        ("jacobian_rms_N", "Jacobian RMS error [N]"),
        ("jacobian_r2", "Jacobian R²"),
        ("ez_r2", "e_z R² (vs true F_z)"),
        ("singular_ticks", "ticks not scored (near singular)"),
    )
    rows = []
    for method, tr in report.traces.items():
        proxy: Mapping[str, Any] | None = tr.proxy
        if not proxy:
            continue
        for key, title in names:
            values = proxy.get(key) or [None] * N_LEGS
            rows.append([f"{title}, {method}", *values])
    return [markdown_table(_legs_header(), rows), ""] if rows else ["(needs simulator truth)", ""]


def _premise(report: PaperReport) -> list[str]:
    rows = []
    for method, prem in report.premise.items():
        if prem is None:
            continue
        legs, spread, one_k = prem
        rows.append([f"|F|/E [N/mm], {method}", *(p.k_n_per_mm for p in legs)])
        rows.append([f"R² of the leg's own line, {method}", *(p.r2 for p in legs)])
        rows.append([f"ticks fitted, {method}", *(p.ticks for p in legs)])
        tail = "—" if spread is None else f"{spread:.2f}"
        rel = "—" if one_k is None else f"{one_k:.0%}"
        rows.append([f"spread (max/min), {method}: {tail}; one k: {rel} RMS error", *[""] * 6])
    return [markdown_table(_legs_header(), rows), ""] if rows else ["(needs simulator truth)", ""]


def markdown(report: PaperReport, figures: Mapping[str, str] | None = None, level: int = 1) -> str:
    """The whole report; ``figures``: method -> image path to link (relative to the file);
    ``level``: the depth of its title (2: a section of another document)."""
    d = report.to_dict()
    h1, h2 = "#" * level, "#" * (level + 1)
    sources = ", ".join(
        f"{m}: {tr.source} ({tr.servo} servos, {tr.ticks} ticks)" for m, tr in report.traces.items()
    )
    out = [
        f"{h1} The paper's experiment (IV-D, IV-E) reproduced",
        "",
        f"Runs: {sources}.",
        "",
        f"{d['passed']} rows pass, {d['failed']} fail, {d['not_measured']} not measured.",
        "",
        rows_table(report.rows),
        "",
        f"{h2} Tolerances",
        "",
        *(f"- {name}: {text}" for name, text in d["tolerances"].items()),
        "",
        f"{h2} Contact kept (IV-C)",
        "",
        "Each hook from simulator truth: touching a rung, and how hard while its leg does not "
        "support (s_z = 0).",
        "",
        *_contact(report),
        f"{h2} The position error as a force signal",
        "",
        "The force proxy of `asterisk sim` (`force_proxy`, docs/simulation.md): the servo "
        "torque law on the joint errors through the leg Jacobian against the true hook force, "
        "and the paper's scalar e_z against the true vertical force.",
        "",
        *_proxy(report),
        "The paper's premise (IV-B): with the same compliance, the same position error means the "
        "same force. Each leg's |F| = k·E, fitted over the ticks it supports and touches a rung:",
        "",
        *_premise(report),
    ]
    for method, path in (figures or {}).items():
        fig = "Fig. 9" if method == "proposed" else "Fig. 10"
        out += [f"![{fig} reproduced: {method} method]({path})", ""]
    return "\n".join(out).rstrip() + "\n"
