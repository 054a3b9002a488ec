"""Campaign specs, run ids, the catalogue and the query layer, without a cluster."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pandas as pd
import pytest

from asterisk_logs.campaign import CampaignError, CampaignSpec, runs
from asterisk_logs.campaign import jobs as jobs_module
from asterisk_logs.campaign.catalogue import CATALOGUE, query, write_catalogue
from asterisk_logs.campaign.compare import plot_metric
from asterisk_logs.campaign.jobs import expand
from asterisk_logs.run import RunSpec

GRID = textwrap.dedent("""
    mode = "run"
    [base]
    scenario = "paper-lift"
    duration = 0.5
    [grid]
    controller = ["proposed", "previous"]
    K1z = [0.05, 0.1]
    l = [280, 300]
    [[runs]]
    scenario = "hold"
    seed = 3
""")


def _spec(tmp_path: Path, text: str = GRID) -> CampaignSpec:
    path = tmp_path / "c.toml"
    path.write_text(text)
    return CampaignSpec.from_toml(path)


def test_grid_and_list_expand_into_validated_runspecs(tmp_path: Path) -> None:
    jobs = expand(_spec(tmp_path))
    specs = [RunSpec.from_json(j.payload) for j in jobs]
    # proposed: 2 K1z x 2 l; previous has no K1z: 2 l only; then the listed hold run.
    assert len(jobs) == 4 + 2 + 1
    proposed = [s for s in specs if s.controller == "proposed" and s.scenario == "paper-lift"]
    assert sorted((dict(s.overrides)["K1z"], s.rung_spacing_m) for s in proposed) == [
        ("0.05", 0.28),
        ("0.05", 0.3),
        ("0.1", 0.28),
        ("0.1", 0.3),
    ]
    assert all(not s.overrides for s in specs if s.controller == "previous")
    hold = specs[-1]
    assert (hold.scenario, hold.seed, hold.duration_s) == ("hold", 3, 0.5)
    assert len({j.run_id for j in jobs}) == len(jobs)


def test_run_id_is_the_content_hash_with_the_version(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    first = [j.run_id for j in expand(_spec(tmp_path))]
    assert first == [j.run_id for j in expand(_spec(tmp_path))]
    # The same values written otherwise are the same runs.
    same = GRID.replace("[0.05, 0.1]", '["0.050", "0.10"]').replace("0.5\n", "0.50\n")
    assert [j.run_id for j in expand(_spec(tmp_path, same))] == first
    monkeypatch.setattr(jobs_module, "__version__", "99.0")
    assert not set(first) & {j.run_id for j in expand(_spec(tmp_path))}


def test_an_edited_controller_file_is_a_new_run(tmp_path: Path) -> None:
    ctl = tmp_path / "mine.py"
    ctl.write_text("from asterisk_logs.controllers import ForceDistributionController as Mine\n")
    text = '[base]\nscenario = "hold"\nduration = 0.2\ncontroller = "mine.py:Mine"\n'
    before = expand(_spec(tmp_path, text))
    assert RunSpec.from_json(before[0].payload).controller == f"{ctl.resolve()}:Mine"
    ctl.write_text(ctl.read_text() + "# changed\n")
    assert expand(_spec(tmp_path, text))[0].run_id != before[0].run_id


def test_stored_spec_reads_back_as_the_same_campaign(tmp_path: Path) -> None:
    spec = _spec(tmp_path)
    again = CampaignSpec.from_dict(__import__("tomllib").loads(spec.to_toml()))
    assert [j.run_id for j in expand(again)] == [j.run_id for j in expand(spec)]


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("[grid]\nKzz = [1, 2]\n", "unknown parameter 'Kzz'"),
        ("[grid]\nK1z = [0.1, 7]\n", "outside its range"),
        ('[grid]\ncontroller = ["nope"]\n', "unknown controller 'nope'"),
        ("[grid]\nl = [50]\n", "rung spacing"),
        ('[grid]\nseed = ["x"]\n', "whole number"),
        ("[grid]\nK1z = []\n", "has no values"),
        ("[grid]\nK1z = [0.1, 0.1]\n", "repeats a value"),
        ('mode = "fly"\n', "mode = 'fly'"),
        ("colour = 1\n", "unknown keys"),
        ('mode = "replay"\n', "without logs"),
        ('[base]\nrungs = 2\nscenario = "hold"\n', "--rungs 2 with --scenario hold"),
        ("[grid\n", "is not TOML"),
    ],
)
def test_bad_spec_is_refused_naming_the_problem(tmp_path: Path, text: str, says: str) -> None:
    with pytest.raises(CampaignError) as err:
        expand(_spec(tmp_path, text))
    assert says in str(err.value)


def test_catalogue_is_replaced_whole_and_queried(tmp_path: Path) -> None:
    rows = [
        {
            "run_id": "a",
            "status": "done",
            "controller": "proposed",
            "K1z": "0.1",
            "peak_E_mm": 20.0,
        },
        {"run_id": "b", "status": "failed", "controller": "previous", "K1z": None, "error": "x"},
    ]
    write_catalogue(tmp_path, rows)
    assert [p.name for p in tmp_path.iterdir()] == [CATALOGUE]  # no temporary file left
    frame = runs(tmp_path)
    assert frame["K1z"].dtype == float  # parameter text stored as numbers
    assert list(runs(tmp_path, "controller == 'proposed' and peak_E_mm > 10")["run_id"]) == ["a"]
    with pytest.raises(CampaignError, match="write a pandas query"):
        query(frame, "peak_E_mm >")
    with pytest.raises(CampaignError, match=r"has no runs\.parquet"):
        runs(tmp_path / "missing")


def test_plot_writes_a_png_and_refuses_unknown_columns(tmp_path: Path) -> None:
    frame = pd.DataFrame(
        {
            "status": ["done"] * 3,
            "K1z": [0.05, 0.1, None],
            "controller": ["proposed", "proposed", "previous"],
            "peak_E_mm": [23.7, 23.1, 35.7],
        }
    )
    out = plot_metric(frame, "peak_E_mm", "K1z", "controller", tmp_path / "m.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(CampaignError, match="'E_max' is not a column"):
        plot_metric(frame, "E_max", "K1z", None, tmp_path / "n.png")


def test_the_shipped_robustness_campaign_is_the_scripts_climbs() -> None:
    import re  # noqa: PLC0415
    import tomllib  # noqa: PLC0415

    root = Path(__file__).resolve().parents[2]
    page = (root / "docs" / "campaigns.md").read_text()
    section = page.split("### The robustness benchmark as a campaign", 1)[1]
    text = re.findall(r"```toml\n(.*?)```", section, flags=re.S)[0]
    shipped = (root / "campaigns" / "robustness.toml").read_text()
    assert shipped.split("\n", 1)[1] == text  # the page shows the file as it is
    spec = CampaignSpec.from_toml(root / "campaigns" / "robustness.toml")
    points = spec.points()
    # benchmarks/robustness.py: 22 spacings x 2 controllers x 2 servo laws, then 20 seeds
    # per controller at 300 mm with realistic servos.
    assert len(points) == 22 * 2 * 2 + 2 * 20
    nominal = {(p["controller"], p["realistic"], p["l"]) for p in points if "seed" not in p}
    assert len(nominal) == 88 and {mm for _, _, mm in nominal} == set(range(245, 351, 5))
    seeded = [p for p in points if "seed" in p]
    assert {(p["l"], p["realistic"]) for p in seeded} == {(300, True)}
    assert sorted({p["seed"] for p in seeded}) == list(range(1, 21))
    again = CampaignSpec.from_dict(tomllib.loads(spec.to_toml()))
    assert again.points() == points
