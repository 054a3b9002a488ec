"""Tests of asterisk_logs.analysis.paper*: each row of the reproduction report is what the run's
arrays say (recomputed here by hand), the tolerances cut where they say, a log gives the rows its
run gave, and the Markdown and figures carry every row."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from asterisk_logs.analysis import paper_metrics as pm
from asterisk_logs.analysis.paper import (
    CONTACT_MIN,
    EQUAL_MIN,
    LIGHT_SHARE,
    PLOT_MM,
    PLOT_S,
    PREMISE_SPREAD_MAX,
    PaperReport,
    Row,
    paper_report,
)
from asterisk_logs.analysis.paper_figures import FIGURES, write_figures
from asterisk_logs.analysis.paper_render import markdown
from asterisk_logs.analysis.paper_trace import PaperTrace, trace_from_log
from asterisk_logs.cli.paper import simulate_traces
from asterisk_logs.geometry import RobotModel

DT = 0.0176


@pytest.fixture(scope="module")
def traces(model: RobotModel) -> dict[str, PaperTrace]:
    """The paper-lift of both methods, simulated once for the module."""
    return simulate_traces(model)


@pytest.fixture(scope="module")
def report(traces: dict[str, PaperTrace]) -> PaperReport:
    return paper_report(traces["proposed"], traces["previous"])


def _row(report: PaperReport, key: str) -> Row:
    (row,) = [r for r in report.rows if r.key == key]
    return row


# ----------------------------------------------------------------- rows against hand-made oracles


def _first_change(tr: PaperTrace, leg: int, up: bool) -> float | None:
    on = tr.s_z[:, leg] > 0
    for t in range(tr.lift_start, tr.ticks):
        if on[t] == up and on[t - 1] != up:
            return t * DT
    return None


def _longest_only(tr: PaperTrace, legs: set[int], lo: float, hi: float) -> float:
    best = run = 0
    for t in range(tr.ticks):
        ok = {i for i in range(6) if tr.s_z[t, i] > 0} == legs and lo <= t * DT <= hi
        run = run + 1 if ok else 0
        best = max(best, run)
    return best * DT


def test_proposed_rows_are_the_runs_numbers(report: PaperReport) -> None:
    tr = report.traces["proposed"]
    still = tr.E[tr.lift_start - 1] * 1e3
    side = still[[1, 2, 4, 5]]
    row = _row(report, "proposed.still_E")
    assert row.value == pytest.approx(side.tolist())
    assert row.passed == all(abs(v - 5.0) <= PLOT_MM for v in side)
    assert _row(report, "proposed.still_E3_largest").passed == (int(np.argmax(still)) == 3)

    drop = [_first_change(tr, leg, up=False) for leg in (2, 4)]
    row = _row(report, "proposed.legs_2_4_drop")
    assert row.value == pytest.approx(drop)
    lo, hi = 5.0 - PLOT_S, 7.0 + PLOT_S
    assert row.passed == all(t is not None and lo <= t <= hi for t in drop)
    join = _first_change(tr, 0, up=True)
    row = _row(report, "proposed.leg_0_joins")
    assert row.value == pytest.approx(join)
    assert row.passed == (join is not None and lo <= join <= hi)
    span = _longest_only(tr, {1, 3, 5}, lo, hi)
    row = _row(report, "proposed.only_1_3_5")
    assert row.value == pytest.approx(span)
    assert row.passed == (span >= PLOT_S)

    assert _row(report, "proposed.start_support").value == [i for i in range(6) if tr.s_z[0, i] > 0]
    peak = tr.E.max() * 1e3
    row = _row(report, "proposed.peak_E")
    assert row.value == pytest.approx(peak)
    assert row.passed == (abs(peak - 20.0) <= PLOT_MM)
    lift_peak = tr.E[tr.lift_start : tr.lift_end].max() * 1e3
    assert _row(report, "proposed.peak_E_lift").value == pytest.approx(lift_peak)
    assert lift_peak < peak  # today's start transient is the larger: the rows differ
    row = _row(report, "proposed.rise")
    assert row.value == pytest.approx(tr.rise_m * 1e3)


def test_previous_rows_are_the_runs_numbers(report: PaperReport) -> None:
    tr = report.traces["previous"]
    ez = tr.e[tr.lift_start : tr.lift_end, :, 2] * 1e3
    rms = np.sqrt((ez[:, [1, 3, 5]] ** 2).mean(axis=0))
    row = _row(report, "previous.equal_ez")
    assert row.value == pytest.approx(rms.min() / rms.max())
    assert row.passed == (rms.min() / rms.max() >= EQUAL_MIN)
    peak_ez = np.abs(tr.e[:, [1, 3, 5], 2]).max() * 1e3
    row = _row(report, "previous.peak_ez")
    assert row.value == pytest.approx(peak_ez)
    assert row.passed == (abs(peak_ez - 35.0) <= PLOT_MM)
    peak_E = tr.E.max() * 1e3
    assert _row(report, "previous.peak_E").value == pytest.approx(peak_E)

    ours = report.traces["proposed"].E.max() * 1e3
    row = _row(report, "ratio_peak_ez")
    assert row.value == pytest.approx(ours / peak_ez)
    assert row.passed == (17.5 / 37.5 <= ours / peak_ez <= 22.5 / 32.5)
    row = _row(report, "ratio_peak_E")
    assert row.value == pytest.approx(ours / peak_E)
    assert row.passed == (17.5 / 47.5 <= ours / peak_E <= 22.5 / 42.5)


def test_contact_rows_are_simulator_truth(report: PaperReport) -> None:
    tr = report.traces["proposed"]
    assert tr.touching is not None and tr.force_n is not None
    fractions = tr.touching.mean(axis=0)
    row = _row(report, "proposed.contact")
    assert row.value == pytest.approx(fractions.tolist())
    assert row.passed == bool(fractions.min() >= CONTACT_MIN)
    force = np.linalg.norm(tr.force_n, axis=-1)
    p95 = [
        np.percentile(force[(tr.s_z[:, i] <= 0) & tr.touching[:, i], i], 95)
        for i in range(6)
        if ((tr.s_z[:, i] <= 0) & tr.touching[:, i]).any()
    ]
    row = _row(report, "proposed.light")
    assert row.value == pytest.approx(max(p95))
    assert row.passed == (max(p95) <= LIGHT_SHARE * tr.weight_n / 3)

    prev = report.traces["previous"]
    assert prev.touching is not None
    off = prev.touching.mean(axis=0)[[0, 2, 4]]
    assert _row(report, "previous.kept_off").value == pytest.approx(off.tolist())


def test_premise_row_is_a_per_leg_stiffness_fit(report: PaperReport) -> None:
    for method in ("proposed", "previous"):
        tr = report.traces[method]
        assert tr.touching is not None and tr.force_n is not None
        force = np.linalg.norm(tr.force_n, axis=-1)
        ks = []
        for leg in range(6):
            on = tr.touching[:, leg] & (tr.s_z[:, leg] > 0) & (tr.E[:, leg] > 0)
            if on.sum() >= pm.MIN_PREMISE_TICKS:
                x = tr.E[on, leg][:, None] * 1e3
                ks.append(np.linalg.lstsq(x, force[on, leg], rcond=None)[0][0])
        row = _row(report, f"{method}.premise")
        assert row.value == pytest.approx(max(ks) / min(ks))
        assert row.passed == (max(ks) / min(ks) <= PREMISE_SPREAD_MAX)


def test_every_row_has_a_verdict_and_a_stated_tolerance(report: PaperReport) -> None:
    assert len(report.rows) == 20
    assert len({r.key for r in report.rows}) == len(report.rows)
    for r in report.rows:
        assert r.passed in (True, False), r.key  # a simulated run measures every row
        assert r.tolerance and r.paper and r.ours
    d = json.loads(json.dumps(report.to_dict()))
    assert d["passed"] + d["failed"] == 20
    assert d["methods"]["proposed"]["force_proxy"] == report.traces["proposed"].proxy


# ---------------------------------------------------------------------- a log gives the same rows


@pytest.fixture(scope="module")
def logged(model: RobotModel, tmp_path_factory: pytest.TempPathFactory) -> dict[str, PaperTrace]:
    from asterisk_logs.controllers import make_controller  # noqa: PLC0415
    from asterisk_logs.scenarios import prepare  # noqa: PLC0415
    from recorder.simulated import record_sim  # noqa: PLC0415

    out = {}
    folder = tmp_path_factory.mktemp("paper")
    for method in ("proposed", "previous"):
        ctl = make_controller(method, model)
        scenario, runner = prepare("paper-lift", ctl, model.ladder.rung_spacing_m)
        path = folder / f"{method}.mcap"
        record_sim(model, runner, method, scenario, path)
        out[method] = trace_from_log(path)
    return out


def test_a_log_gives_the_rows_of_its_run(
    traces: dict[str, PaperTrace], logged: dict[str, PaperTrace]
) -> None:
    for method in ("proposed", "previous"):
        a, b = traces[method], logged[method]
        for name in ("E", "e", "s_z", "f_m", "touching", "force_n"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
        assert a.proxy == b.proxy  # the simulator's force proxy, on the log's records
        assert (a.lift_start, a.lift_end, a.fell) == (b.lift_start, b.lift_end, b.fell)
        assert b.rise_m == pytest.approx(a.rise_m, abs=1e-3)
    ours = paper_report(traces["proposed"], traces["previous"]).rows
    theirs = paper_report(logged["proposed"], logged["previous"]).rows
    assert [(r.key, r.passed, r.value) for r in ours] == [
        (r.key, r.passed, pytest.approx(r.value)) for r in theirs
    ]


def test_one_method_alone_leaves_out_the_comparison(traces: dict[str, PaperTrace]) -> None:
    rows = paper_report(None, traces["previous"]).rows
    assert {r.method for r in rows} == {"previous"}
    assert not any(r.key.startswith("ratio") for r in rows)


def test_a_trace_without_truth_leaves_those_rows_unmeasured(
    traces: dict[str, PaperTrace],
) -> None:
    bare = replace(traces["proposed"], touching=None, force_n=None, proxy=None)
    rows = {r.key: r for r in paper_report(bare, None).rows}
    for key in ("proposed.contact", "proposed.light", "proposed.premise"):
        assert rows[key].passed is None
    assert rows["proposed.peak_E"].passed is not None
    assert "needs simulator truth" in markdown(paper_report(bare, None))


# ------------------------------------------------------------ metrics on traces built in code


def _trace(ticks: int = 400, **arrays: Any) -> PaperTrace:
    zeros = np.zeros((ticks, 6))
    base: dict[str, Any] = {
        "method": "proposed",
        "source": "test",
        "servo": "ideal",
        "period_s": DT,
        "lift_start": 200,
        "lift_end": 350,
        "weight_n": 25.5,
        "E": zeros,
        "e": np.zeros((ticks, 6, 3)),
        "s_z": zeros,
        "f_m": zeros,
        "touching": np.ones((ticks, 6), dtype=bool),
        "force_n": np.zeros((ticks, 6, 3)),
        "proxy": None,
        "fell": False,
        "rise_m": 0.3,
    }
    return PaperTrace(**(base | arrays))


@pytest.mark.parametrize(("side_mm", "passes"), [(5.0, True), (7.4, True), (7.6, False)])
def test_still_error_row_cuts_at_the_plot_reading(side_mm: float, passes: bool) -> None:
    E = np.full((400, 6), side_mm * 1e-3)
    E[:, 3] = 0.015
    E[:, 0] = 0.0
    rows = {r.key: r for r in paper_report(_trace(E=E), None).rows}
    assert rows["proposed.still_E"].passed is passes
    assert rows["proposed.still_E3_largest"].passed is True


def test_support_switch_times_and_the_1_3_5_span() -> None:
    s_z = np.zeros((600, 6))
    s_z[:, [1, 3, 5]] = 1.0
    s_z[:341, [2, 4]] = 0.5  # drop at tick 341 = 6.00 s
    s_z[370:, 0] = 0.3  # joins at tick 370 = 6.51 s: 29 ticks = 0.51 s of 1, 3, 5 alone
    tr = _trace(600, s_z=s_z, lift_end=500)
    assert pm.first_change_s(tr, 2, to_support=False) == pytest.approx(341 * DT)
    assert pm.first_change_s(tr, 0, to_support=True) == pytest.approx(370 * DT)
    assert pm.first_change_s(tr, 1, to_support=False) is None
    assert pm.only_legs_span_s(tr, (1, 3, 5), (4.75, 7.25)) == pytest.approx(29 * DT)
    rows = {r.key: r for r in paper_report(tr, None).rows}
    assert rows["proposed.only_1_3_5"].passed is True
    s_z[330:, 0] = 0.3  # leg 0 joins before 2 and 4 drop: no 1, 3, 5-only span
    rows = {r.key: r for r in paper_report(_trace(600, s_z=s_z, lift_end=500), None).rows}
    assert rows["proposed.only_1_3_5"].passed is False
    assert rows["proposed.only_1_3_5"].value == 0.0


@pytest.mark.parametrize(("proposed_mm", "passes"), [(18.0, True), (25.5, True), (17.0, False)])
def test_ratio_rows_use_the_interval_of_both_readings(proposed_mm: float, passes: bool) -> None:
    """Previous peak e_z 37.5 mm, E 45 mm: 18/37.5 = 0.48 and 25.5/37.5 = 0.68 lie inside
    17.5/37.5..22.5/32.5 (0.47-0.69), 17/37.5 = 0.45 outside."""
    E = np.zeros((400, 6))
    E[300, 3] = proposed_mm * 1e-3
    e = np.zeros((400, 6, 3))
    e[300, 3, 2] = -0.0375
    e[300, 0, 2] = 0.050  # leg 0 does not support in IV-E: not in its peak e_z
    E_prev = np.zeros((400, 6))
    E_prev[300, 3] = 0.045
    prev = _trace(E=E_prev, e=e, method="previous")
    rows = {r.key: r for r in paper_report(_trace(E=E), prev).rows}
    assert rows["previous.peak_ez"].value == pytest.approx(37.5)
    assert rows["previous.peak_ez"].passed is True
    assert rows["ratio_peak_ez"].value == pytest.approx(proposed_mm / 37.5)
    assert rows["ratio_peak_ez"].passed is passes


def test_premise_holds_for_one_stiffness_and_fails_for_two() -> None:
    rng = np.random.default_rng(1)
    E = rng.uniform(0.002, 0.02, (400, 6))
    s_z = np.ones((400, 6))
    force = np.zeros((400, 6, 3))
    force[..., 2] = 1.2e3 * E  # 1.2 N/mm on every leg
    rows, spread, one_k = pm.premise(_trace(E=E, s_z=s_z, force_n=force)) or ([], None, None)
    assert spread == pytest.approx(1.0)
    assert one_k == pytest.approx(0.0, abs=1e-12)
    assert all(r.k_n_per_mm == pytest.approx(1.2) for r in rows)
    force[:, 3, 2] *= 2.0  # leg 3 twice as stiff: equal errors, twice the force
    result = pm.premise(_trace(E=E, s_z=s_z, force_n=force))
    assert result is not None and result[1] == pytest.approx(2.0)
    row = paper_report(_trace(E=E, s_z=s_z, force_n=force), None).rows[-1]
    assert PREMISE_SPREAD_MAX < 2.0
    assert row.key == "proposed.premise" and row.passed is False


def test_contact_table_counts_the_free_ticks() -> None:
    s_z = np.ones((400, 6))
    s_z[100:, 0] = 0.0  # leg 0 free on 300 ticks, touching on 150 of them with 1 N
    touching = np.ones((400, 6), dtype=bool)
    touching[250:, 0] = False
    force = np.zeros((400, 6, 3))
    force[:250, 0, 2] = 1.0
    table = pm.contact_table(_trace(s_z=s_z, touching=touching, force_n=force))
    assert table is not None
    assert table[0].free_ticks == 300
    assert table[0].free_touching == pytest.approx(0.5)
    assert table[0].touching == pytest.approx(250 / 400)
    assert table[0].free_force_p95_n == pytest.approx(1.0)
    assert table[1].free_touching is None


# ------------------------------------------------------------------------- Markdown and figures


def test_markdown_and_figures_carry_every_row(report: PaperReport, tmp_path: Path) -> None:
    paths = write_figures(report, tmp_path)
    assert {p.name for p in paths.values()} == set(FIGURES.values())
    for p in paths.values():
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = markdown(report, {m: p.name for m, p in paths.items()})
    for r in report.rows:
        assert r.claim.replace("|", "\\|") in text
    assert text.count("**FAIL**") == len(report.failed)
    assert "(paper-fig9.png)" in text and "(paper-fig10.png)" in text
    assert "Jacobian RMS error [N], proposed" in text


def test_the_docs_page_carries_every_row(report: PaperReport) -> None:
    """docs/paper.md holds the command's output below its marker (regenerated as it says)."""
    page = (Path(__file__).resolve().parents[2] / "docs" / "paper.md").read_text()
    head, marker, generated = page.partition("\n<!-- generated below")
    assert marker and "--markdown >> docs/paper.md" in head
    for r in report.rows:
        assert r.claim.replace("|", "\\|") in generated, r.key


def test_a_run_that_ended_before_the_lift_fails_its_rows_without_raising() -> None:
    short = _trace(120, fell=True, rise_m=-0.09)
    rows = {r.key: r for r in paper_report(short, replace(short, method="previous")).rows}
    for key in ("proposed.rise", "proposed.peak_E_lift", "previous.equal_ez", "previous.rise"):
        assert rows[key].passed is False, key
    assert rows["proposed.legs_2_4_drop"].value == [None, None]
    json.dumps(PaperReport(list(rows.values()), {}).to_dict())
