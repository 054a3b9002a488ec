"""Measure the paper's lift (IV-D, IV-E) again and print, or write, its tables in
docs/simulation.md ("Reproduction of IV-D / IV-E" and "The position error as a force signal").

    python docs/results.py           # print the tables (about 20 s)
    python docs/results.py --write   # replace them between the page's results markers
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import re
import sys
from pathlib import Path
from typing import Any

PAGE = Path(__file__).resolve().parent / "simulation.md"
BEGIN, END = "<!-- results: paper-lift -->", "<!-- /results -->"
PROXY_BEGIN = "<!-- results: force-proxy -->"
#: column title -> the sim arguments of that controller.
PREVIOUS = "previous (eq. 11 printed, default)"
COLUMNS = {
    "proposed": ["--controller", "proposed"],
    PREVIOUS: ["--controller", "previous"],
    "previous-text (e_z3)": ["--controller", "previous-text"],
}
PAPER = {
    "fell": "no",
    "body rise (truth) [mm]": "300",
    "legs with s_z > 0, start of the lift": "1, 2, 3, 4, 5",
    "legs with s_z > 0, end of the lift": "1, 3, 5; s_z0 rises above 0 at 5-7 s",
    "E after 200 samples [mm], legs 0-5 (ideal)": "1, 2, 4, 5 ≈ 5; E3 largest",
    "peak E [mm]": "≈ 20 (previous ≈ 45)",
    "peak e_z [mm], legs 1 and 5 / leg 3 (ideal)": "previous ≈ 35",
    "most saturated servo (share of ticks)": "—",
}


def _sim(args: list[str]) -> dict[str, Any]:
    from asterisk_logs.cli import main  # noqa: PLC0415

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        main(["sim", "paper-lift", *args, "--json", "--no-progress"])
    summary: dict[str, Any] = json.loads(out.getvalue())
    return summary


def _legs(values: list[int]) -> str:
    return ", ".join(map(str, values))


def _cells(ideal: dict[str, Any], real: dict[str, Any]) -> dict[str, str]:
    def both(key: str, fmt: str = "{:.1f}", scale: float = 1.0) -> str:
        return " / ".join(fmt.format(s[key] * scale) for s in (ideal, real))

    e_end, ez = ideal["E_end_of_still_mm"], ideal["peak_ez_mm"]
    return {
        "fell": " / ".join("yes" if s["fell"] else "no" for s in (ideal, real)),
        "body rise (truth) [mm]": both("rise_m", scale=1e3),
        "legs with s_z > 0, start of the lift": _legs(ideal["sz_active_start"]),
        "legs with s_z > 0, end of the lift": _legs(ideal["sz_active_end"]),
        "E after 200 samples [mm], legs 0-5 (ideal)": ", ".join(f"{v:.1f}" for v in e_end),
        "peak E [mm]": " / ".join(f"{max(s['peak_E_mm']):.1f}" for s in (ideal, real)),
        "peak e_z [mm], legs 1 and 5 / leg 3 (ideal)": f"{max(ez[1], ez[5]):.1f} / {ez[3]:.1f}",
        "most saturated servo (share of ticks)": both(
            "saturated_servo_max_fraction", "{:.1f} %", 100.0
        ),
    }


#: Rows of the force-proxy table: (title, method, servo, force_proxy key).
PROXY_ROWS = (
    ("Jacobian RMS error [N], proposed, ideal", "proposed", "ideal", "jacobian_rms_N"),
    ("Jacobian R², proposed, ideal", "proposed", "ideal", "jacobian_r2"),
    ("Jacobian RMS error [N], proposed, realistic", "proposed", "realistic", "jacobian_rms_N"),
    ("Jacobian R², proposed, realistic", "proposed", "realistic", "jacobian_r2"),
    ("e_z R² (vs true F_z), proposed, ideal", "proposed", "ideal", "ez_r2"),
    ("Jacobian RMS error [N], previous, ideal", "previous", "ideal", "jacobian_rms_N"),
    ("Jacobian R², previous, ideal", "previous", "ideal", "jacobian_r2"),
    ("Jacobian R², previous, realistic", "previous", "realistic", "jacobian_r2"),
)  # fmt: skip


def runs() -> dict[str, tuple[dict[str, Any], dict[str, Any]]]:
    """Each column's (ideal, realistic) summaries, measured now."""
    return {title: (_sim(args), _sim([*args, "--realistic"])) for title, args in COLUMNS.items()}


def table(measured: dict[str, tuple[dict[str, Any], dict[str, Any]]] | None = None) -> str:
    """The results table (ideal / realistic servos in each cell)."""
    columns = {title: _cells(*pair) for title, pair in (measured or runs()).items()}
    lines = [
        "| quantity | paper | " + " | ".join(COLUMNS) + " |",
        "|---|---|" + "---|" * len(COLUMNS),
    ]
    for row, paper in PAPER.items():
        lines.append(f"| {row} | {paper} | " + " | ".join(c[row] for c in columns.values()) + " |")
    return "\n".join(lines)


def proxy_table(measured: dict[str, tuple[dict[str, Any], dict[str, Any]]]) -> str:
    """The force-proxy table of the default proposed and previous runs, per leg."""
    by_method = {"proposed": measured["proposed"], "previous": measured[PREVIOUS]}
    lines = ["| leg | 0 | 1 | 2 | 3 | 4 | 5 |", "|---|---|---|---|---|---|---|"]
    for title, method, servo, key in PROXY_ROWS:
        summary = by_method[method][0 if servo == "ideal" else 1]
        lines.append(
            f"| {title} | " + " | ".join(f"{v:.2f}" for v in summary["force_proxy"][key]) + " |"
        )
    return "\n".join(lines)


def main() -> int:
    """Print the table, or (``--write``) put it into docs/simulation.md."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="replace the table in the page")
    args = parser.parse_args()
    measured = runs()
    tables = {BEGIN: table(measured), PROXY_BEGIN: proxy_table(measured)}
    if not args.write:
        print("\n\n".join(tables.values()))
        return 0
    page = PAGE.read_text()
    for begin, text in tables.items():
        pattern = re.compile(re.escape(begin) + ".*?" + re.escape(END), re.S)
        if not pattern.search(page):
            print(f"error: {PAGE} has no {begin} ... {END} markers", file=sys.stderr)
            return 2
        page = pattern.sub(lambda _, b=begin, t=text: f"{b}\n{t}\n{END}", page)
    PAGE.write_text(page)
    print(f"wrote the tables into {PAGE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
