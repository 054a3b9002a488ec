"""Measure the paper's lift (IV-D, IV-E) again and print, or write, its table in
docs/simulation.md ("Reproduction of IV-D / IV-E").

    python docs/results.py           # print the table (about 20 s)
    python docs/results.py --write   # replace it between the page's results markers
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
#: column title -> the sim arguments of that controller.
COLUMNS = {
    "proposed": ["--controller", "proposed"],
    "previous (eq. 11 printed, default)": ["--controller", "previous"],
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


def table() -> str:
    """The results table, measured now (ideal / realistic servos in each cell)."""
    columns = {
        title: _cells(_sim(args), _sim([*args, "--realistic"])) for title, args in COLUMNS.items()
    }
    lines = [
        "| quantity | paper | " + " | ".join(COLUMNS) + " |",
        "|---|---|" + "---|" * len(COLUMNS),
    ]
    for row, paper in PAPER.items():
        lines.append(f"| {row} | {paper} | " + " | ".join(c[row] for c in columns.values()) + " |")
    return "\n".join(lines)


def main() -> int:
    """Print the table, or (``--write``) put it into docs/simulation.md."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="replace the table in the page")
    args = parser.parse_args()
    text = table()
    if not args.write:
        print(text)
        return 0
    page = PAGE.read_text()
    pattern = re.compile(re.escape(BEGIN) + ".*?" + re.escape(END), re.S)
    if not pattern.search(page):
        print(f"error: {PAGE} has no {BEGIN} ... {END} markers", file=sys.stderr)
        return 2
    PAGE.write_text(pattern.sub(lambda _: f"{BEGIN}\n{text}\n{END}", page))
    print(f"wrote the table into {PAGE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
