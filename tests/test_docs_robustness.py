"""docs/robustness_table.py: the robustness tables of a campaign catalogue (one written here
with the campaign's own writer), the criteria the same as benchmarks/robustness.py's, and the
page's markers."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from asterisk_logs.campaign.catalogue import write_catalogue
from asterisk_logs.campaign.criteria import climb_miss

ROOT = Path(__file__).resolve().parents[1]


def _load(path: Path, name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def table() -> ModuleType:
    return _load(ROOT / "docs" / "robustness_table.py", "robustness_table")


def _climb(controller: str, servo: str, l_mm: float, seed: int | None = None, **bad: Any) -> Any:
    """A catalogue row of a 3-rung climb that passed, with ``bad`` changing what it measured."""
    row = {
        "run_id": f"{controller}-{servo}-{l_mm}-{seed}",
        "kind": "run",
        "status": "done",
        "error": None,
        "scenario": "climb",
        "controller": controller,
        "servo": servo,
        "l_mm": l_mm,
        "rungs": 3,
        "seed": seed,
        "fell": False,
        "stop_reason": None,
        "gait_stop": "done",
        "rungs_climbed": 3,
        "rise_m": 3 * l_mm / 1000.0 + 0.004,
        "hooks_seated_right": True,
        "saturated_servo_max_fraction": 0.01,
        "wall_s": 30.0,
    }
    return row | bad


FAILED = {"status": "failed", "error": "ZeroDivisionError: boom", "fell": None}
#: A gait fault: the two climbs that named it, with different measured numbers, share a row.
STRUCK = "gait fault: leg 4 struck the rung with a prong {} mm out on every try"
FELL = {"fell": True, "stop_reason": "fall: body dropped", "rungs_climbed": 1, "gait_stop": "fall"}
ROWS = [
    *(_climb("proposed", "ideal", mm) for mm in (290, 295, 300)),
    _climb("proposed", "realistic", 290),
    _climb("proposed", "realistic", 295, saturated_servo_max_fraction=0.08),
    _climb("proposed", "realistic", 300),
    _climb("previous", "ideal", 290, **FELL),
    _climb("previous", "ideal", 295, rungs_climbed=2, gait_stop="stuck", rise_m=0.59),
    _climb("previous", "ideal", 300, rise_m=0.85),
    *(_climb("previous", "realistic", mm) for mm in (290, 295)),
    _climb("previous", "realistic", 300, **FAILED),
    *(_climb("proposed", "realistic", 300, seed) for seed in (1, 2, 3, 4)),
    _climb("previous", "realistic", 300, 1),
    _climb("previous", "realistic", 300, 2, hooks_seated_right=False),
    *(
        _climb("previous", "realistic", 300, seed, rungs_climbed=n, gait_stop=STRUCK.format(mm))
        for seed, n, mm in ((3, 1, 19), (4, 2, 22))
    ),
    {"run_id": "a-lift", "status": "done", "scenario": "paper-lift", "controller": "proposed"},
]


@pytest.fixture()
def campaign(tmp_path: Path) -> Path:
    write_catalogue(tmp_path, ROWS)
    return tmp_path


def test_tables_count_each_group_and_name_each_failure(table: ModuleType, campaign: Path) -> None:
    text = table.tables(campaign)
    assert "| proposed, ideal, 290–300 mm, every 5 mm | 3/3 (100 %) | 100 % |" in text
    assert "| proposed, realistic, 290–300 mm, every 5 mm | 2/3 (67 %) | 100 % (below) |" in text
    assert "| previous, ideal, 290–300 mm, every 5 mm | 0/3 (0 %) | 100 % (below) |" in text
    assert "| previous, realistic, 290–300 mm, every 5 mm | 2/3 (67 %) | 100 % (below) |" in text
    assert "| proposed, realistic, 300 mm, 4 seeds | 4/4 (100 %) | 95 % |" in text
    assert "| previous, realistic, 300 mm, 4 seeds | 1/4 (25 %) | 95 % (below) |" in text
    lines = text.splitlines()
    titles = [line.split(" | ")[0] for line in lines if line.startswith("| p")]
    assert titles[:3] == [
        "| proposed, ideal, 290–300 mm, every 5 mm",
        "| proposed, realistic, 290–300 mm, every 5 mm",
        "| proposed, realistic, 300 mm, 4 seeds",
    ]
    by_reason = {line.split(" | ")[0]: line for line in lines if " | " in line}
    assert "| fell | 1 | previous ideal 290 mm (fell (fall: body dropped)) |" in lines
    assert (
        "previous ideal 295 mm (2 rung(s): stuck)"
        in by_reason["| the gait stopped before the last rung"]
    )
    assert (
        "| the gait stopped: leg 4 struck the rung with a prong on every try | 2 | "
        "previous realistic 300 mm seed 3 (1 rung); previous realistic 300 mm seed 4 (2 rungs) |"
        in lines
    )
    assert "previous ideal 300 mm (rose 0.850 m of 0.900)" in text
    assert "proposed realistic 295 mm (a servo at stall 8.0 % of ticks)" in text
    assert (
        "| a hook not seated in its U on the right rung | 1 | previous realistic 300 mm seed 2 |"
        in text
    )
    assert (
        "| the run did not finish (an error) | 1 | previous realistic 300 mm (ZeroDivisionError"
        in text
    )
    assert text.startswith("20 climbs of `asterisk sweep campaigns/robustness.toml`")


def test_the_criteria_are_the_robustness_benchmarks(table: ModuleType) -> None:
    bench = _load(ROOT / "benchmarks" / "robustness.py", "robustness_benchmark")
    done = [r for r in ROWS if r.get("scenario") == "climb" and r["status"] == "done"]
    for row in done:
        spacing = row["l_mm"] / 1000.0
        miss = climb_miss(row, spacing, 3)
        assert bench.verdict(row, spacing) == (None if miss is None else miss.detail), row
    assert sum(climb_miss(r, r["l_mm"] / 1000.0, 3) is None for r in done) == 12


def test_the_benchmark_compares_two_campaign_folders(tmp_path: Path) -> None:
    """``benchmarks/robustness.py --compare A B`` over two campaigns (one per BLAS kernel):
    the climbs and verdicts read from each catalogue, the kernel from its environment."""
    import json  # noqa: PLC0415

    from asterisk_logs.campaign.catalogue import write_environment  # noqa: PLC0415

    bench = _load(ROOT / "benchmarks" / "robustness.py", "robustness_benchmark")
    folders = []
    fell = _climb("proposed", "ideal", 300, fell=True)  # it passed on the other kernel
    other = [fell if r["run_id"] == fell["run_id"] else r for r in ROWS]
    for kernel, rows in (("Haswell", ROWS), ("Sandybridge", other)):
        folder = tmp_path / kernel
        folder.mkdir()
        write_catalogue(folder, rows)
        write_environment(folder, {"OPENBLAS_CORETYPE": kernel})
        folders.append(folder)
    a, b = (bench.load_run(f) for f in folders)
    assert (a["kernel"], b["kernel"]) == ("Haswell", "Sandybridge")
    climbs = [r for r in ROWS if r.get("scenario") == "climb"]
    assert len(a["climbs"]) == len(climbs)
    for got, row in zip(a["climbs"], climbs, strict=True):
        miss = climb_miss(row, row["l_mm"] / 1000.0, 3)
        assert got["reason"] == (None if miss is None else miss.detail)
        assert (got["controller"], got["servo"], got["seed"]) == (
            row["controller"],
            row["servo"],
            row["seed"],
        )
    diff = bench.compare(a["climbs"], b["climbs"])
    assert len(diff) == 1 and diff[0].startswith("('proposed', 'ideal', 300.0, None): pass vs fell")
    (tmp_path / "a.json").write_text(json.dumps(a))
    assert bench.load_run(tmp_path / "a.json") == a


@pytest.mark.parametrize("bad", ["empty", "broken.json"])
def test_the_benchmark_refuses_what_it_cannot_compare(tmp_path: Path, bad: str) -> None:
    """A folder without a catalogue, or a file that is not JSON: an error line, exit 2."""
    import subprocess  # noqa: PLC0415

    path = tmp_path / bad
    if bad == "empty":
        path.mkdir()
    else:
        path.write_text("{")
    out = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "robustness.py"),
            "--compare",
            str(path),
            str(path),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert out.returncode == 2 and out.stderr.startswith("error: --compare")
    assert "Traceback" not in out.stderr


def test_write_replaces_only_the_marked_text(
    table: ModuleType, campaign: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    page = tmp_path / "gait.md"
    before, after = "# Gait\n\nintro\n\n", "\n\n## Next\n\nmore\n"
    page.write_text(f"{before}{table.BEGIN}\nold table\n{table.END}{after}")
    assert table.main([str(campaign), "--write", "--page", str(page)]) == 0
    written = page.read_text()
    assert written.startswith(before + table.BEGIN + "\n20 climbs")
    assert written.endswith(table.END + after)
    assert "old table" not in written and "| previous, ideal" in written
    assert table.main([str(campaign), "--write", "--page", str(page)]) == 0
    assert page.read_text() == written  # the same catalogue writes the same page
    capsys.readouterr()


def test_a_page_without_markers_or_a_folder_without_climbs_is_refused(
    table: ModuleType, campaign: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    page = tmp_path / "gait.md"
    page.write_text("# Gait\n\nno markers here\n")
    assert table.main([str(campaign), "--write", "--page", str(page)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "has no <!-- results: robustness --> ... " in err
    assert page.read_text() == "# Gait\n\nno markers here\n"
    empty = tmp_path / "lifts"
    empty.mkdir()
    write_catalogue(empty, [ROWS[-1]])
    assert table.main([str(empty)]) == 2
    assert "has no climbs" in capsys.readouterr().err
    assert table.main([str(tmp_path / "nowhere")]) == 2
    assert "has no runs.parquet" in capsys.readouterr().err
