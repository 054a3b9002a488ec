"""Print, or write into docs/gait.md, the robustness table of a campaign's catalogue.

The campaign is ``asterisk sweep campaigns/robustness.toml --out DIR`` (the climbs of
benchmarks/robustness.py); each climb is judged by the criteria of docs/gait.md
(:func:`asterisk_logs.campaign.criteria.climb_miss`). Prints the pass rate of the nominal
climbs per controller and servo law, of the perturbed climbs (a seed) per controller, and the
failures by the criterion they missed:

    python docs/robustness_table.py DIR            # print the tables (Markdown)
    python docs/robustness_table.py DIR --write    # replace them between docs/gait.md's markers
"""

from __future__ import annotations

import argparse
import itertools
import json
import re
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from asterisk_logs.campaign.catalogue import ENVIRONMENT, read_catalogue
from asterisk_logs.campaign.criteria import (
    CRITERIA,
    NOMINAL_TARGET,
    PERTURBED_TARGET,
    Miss,
    catalogue_climbs,
)
from asterisk_logs.errors import AsteriskError

PAGE = Path(__file__).resolve().parent / "gait.md"
BEGIN, END = "<!-- results: robustness -->", "<!-- /results -->"
#: The built-in controllers and servo laws first, in this order (others follow as found).
ORDER = {"proposed": 0, "previous-text": 1, "previous": 2, "ideal": 0, "realistic": 1}

Row = dict[str, Any]


class TableError(Exception):
    """A catalogue or page the table cannot be made from or written into."""


def climbs(frame: pd.DataFrame) -> list[Row]:
    """The catalogue's climbs, each with its verdict (``miss``: None or a :class:`Miss`)."""
    try:
        return catalogue_climbs(frame)
    except AsteriskError as err:
        raise TableError(str(err)) from err


def _sorted(values: Iterable[Any]) -> list[Any]:
    return sorted(set(values), key=lambda v: (ORDER.get(str(v), 9), str(v)))


def _spacings(group: list[Row]) -> str:
    mm = sorted({float(r["l_mm"]) for r in group})
    if len(mm) == 1:
        return f"{mm[0]:.0f} mm"
    steps = {round(b - a, 6) for a, b in itertools.pairwise(mm)}
    every = f", every {steps.pop():.0f} mm" if len(steps) == 1 else f", {len(mm)} spacings"
    return f"{mm[0]:.0f}–{mm[-1]:.0f} mm{every}"


def groups(rows: list[Row]) -> list[tuple[str, list[Row], float]]:
    """(row title, its climbs, target) of the pass-rate table: per controller, the nominal
    climbs of each servo law, then the perturbed ones of each servo law and spacing."""
    out = []
    for c in _sorted(r["controller"] for r in rows):
        mine = [r for r in rows if r["controller"] == c]
        for servo in _sorted(r["servo"] for r in mine if r.get("seed") is None):
            group = [r for r in mine if r["servo"] == servo and r.get("seed") is None]
            out.append((f"{c}, {servo}, {_spacings(group)}", group, NOMINAL_TARGET))
        seeded = [r for r in mine if r.get("seed") is not None]
        for servo in _sorted(r["servo"] for r in seeded):
            for mm in sorted({float(r["l_mm"]) for r in seeded if r["servo"] == servo}):
                group = [r for r in seeded if r["servo"] == servo and float(r["l_mm"]) == mm]
                title = f"{c}, {servo}, {mm:.0f} mm, {len(group)} seeds"
                out.append((title, group, PERTURBED_TARGET))
    return out


def _name(row: Row) -> str:
    seed = "" if row.get("seed") is None else f" seed {int(row['seed'])}"
    return f"{row['controller']} {row['servo']} {float(row['l_mm']):.0f} mm{seed}"


def pass_table(rows: list[Row]) -> str:
    """The pass rates (Markdown)."""
    lines = ["| climbs | passed | target |", "|---|---|---|"]
    for title, group, target in groups(rows):
        passed = sum(r["miss"] is None for r in group)
        rate = passed / len(group)
        below = "" if rate >= target else " (below)"
        lines.append(
            f"| {title} | {passed}/{len(group)} ({rate * 100:.0f} %) | "
            f"{target * 100:.0f} %{below} |"
        )
    return "\n".join(lines)


#: How a stopped gait's ``gait_stop`` names its fault.
FAULT = "gait fault: "
#: Measured numbers in a gait fault's text ("(E 8.2 mm)", "19 mm out"), left out of its kind.
_MEASURED = re.compile(r" \((?:E )?[-+\d.]+ mm[^)]*\)| [-+\d.]+ mm out")


def _fault(row: Row) -> str | None:
    """The fault a stopped gait named (its ``gait_stop`` after "gait fault: "), or None."""
    stop = row.get("gait_stop")
    if row["miss"].criterion != "gait" or not str(stop).startswith(FAULT):
        return None
    return str(stop).removeprefix(FAULT)


def _kind(row: Row) -> str:
    """The failure's row: the criterion's meaning, or for a stopped gait the fault it named."""
    fault = _fault(row)
    if fault is None:
        return CRITERIA[row["miss"].criterion]
    return "the gait stopped: " + _MEASURED.sub("", fault)


def failure_table(rows: list[Row]) -> str:
    """The climbs that did not pass, by the first criterion each missed (a stopped gait by the
    fault it named), most frequent first (Markdown)."""
    failed = [r for r in rows if r["miss"] is not None]
    if not failed:
        return "Every climb passed."
    failed.sort(
        key=lambda r: (
            ORDER.get(str(r["controller"]), 9),
            str(r["controller"]),
            ORDER.get(str(r["servo"]), 9),
            float(r["l_mm"]),
            r.get("seed") or 0,
        )
    )
    kinds: dict[str, list[Row]] = {}
    for criterion in CRITERIA:  # criteria in their order, a stopped gait's faults by count
        mine = [r for r in failed if r["miss"].criterion == criterion]
        by_kind: dict[str, list[Row]] = {}
        for r in mine:
            by_kind.setdefault(_kind(r), []).append(r)
        for kind, group in sorted(by_kind.items(), key=lambda kv: (-len(kv[1]), kv[0])):
            kinds[kind] = group
    lines = ["| failure (first criterion missed) | climbs | which |", "|---|---|---|"]
    for kind, group in kinds.items():
        which = "; ".join(_name(r) + _detail(r, kind) for r in group)
        lines.append(f"| {kind.replace('|', '/')} | {len(group)} | {which} |")
    return "\n".join(lines)


def _detail(row: Row, kind: str) -> str:
    """What the climb measured, in brackets (nothing when its row says no more)."""
    miss: Miss = row["miss"]
    if _fault(row) is not None:
        climbed = row.get("rungs_climbed")
        if climbed is None:
            return ""
        n = int(climbed)
        return f" ({n} rung{'' if n == 1 else 's'})"
    return "" if miss.detail == kind else f" ({miss.detail.replace('|', '/')})"


def _source(folder: Path, rows: list[Row]) -> str:
    """Where the numbers come from: the catalogue, and the versions its runs ran with."""
    env: dict[str, Any] = {}
    path = folder / ENVIRONMENT
    if path.is_file():
        env = json.loads(path.read_text())
    versions = env.get("packages", {})
    parts = [
        f"asterisk-logs {versions['asterisk-logs']}" if versions.get("asterisk-logs") else "",
        f"MuJoCo {versions['mujoco']}" if versions.get("mujoco") else "",
        f"numpy {versions['numpy']}" if versions.get("numpy") else "",
        f"BLAS kernel {env.get('OPENBLAS_CORETYPE') or 'default'}" if env else "",
    ]
    made = ", ".join(p for p in parts if p)
    return (
        f"{len(rows)} climbs of `asterisk sweep campaigns/robustness.toml`"
        + (f" ({made})" if made else "")
        + "; tables made by `python docs/robustness_table.py DIR --write`."
    )


def tables(folder: str | Path) -> str:
    """Both tables of the catalogue of ``folder``, with the line saying where they come from."""
    try:
        frame = read_catalogue(folder)
    except AsteriskError as err:
        raise TableError(str(err)) from err
    rows = climbs(frame)
    return "\n\n".join([_source(Path(folder), rows), pass_table(rows), failure_table(rows)])


def write(text: str, page: Path) -> None:
    """Replace what is between the page's robustness markers with ``text``."""
    if not page.is_file():
        raise TableError(f"{page} does not exist: give the page with --page")
    content = page.read_text()
    pattern = re.compile(re.escape(BEGIN) + ".*?" + re.escape(END), re.S)
    if not pattern.search(content):
        raise TableError(f"{page} has no {BEGIN} ... {END} markers: add them where the table goes")
    page.write_text(pattern.sub(lambda _: f"{BEGIN}\n{text}\n{END}", content, count=1))


def main(argv: list[str] | None = None) -> int:
    """Print the tables of DIR's catalogue, or (``--write``) put them into the page."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="the campaign folder (DIR/runs.parquet)")
    parser.add_argument("--write", action="store_true", help="replace the tables in the page")
    parser.add_argument("--page", type=Path, default=PAGE, help="the page (default docs/gait.md)")
    args = parser.parse_args(argv)
    try:
        text = tables(args.folder)
        if args.write:
            write(text, args.page)
    except TableError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"wrote the tables into {args.page}" if args.write else text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
