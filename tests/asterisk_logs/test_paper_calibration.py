"""Tests of the paper calibration: the residuals of a report's rows, the search on a 2-point
grid, and ``asterisk paper --calibrate``'s refusals (exit 2, an error line, no traceback)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from asterisk_logs.analysis.paper import PLOT_MM, paper_report
from asterisk_logs.analysis.paper_residuals import MISS_CAP, miss, residuals, score
from asterisk_logs.analysis.paper_search import SearchSpec, run_search
from asterisk_logs.analysis.paper_search_render import points_csv, search_markdown
from asterisk_logs.analysis.paper_trace import PaperTrace
from asterisk_logs.cli import main

DT = 0.0176
T = 600


def _trace(method: str, rng: np.random.Generator, scale: float = 1.0, **arrays: Any) -> PaperTrace:
    """A paper-lift trace of random but plausible arrays (lift at ticks 200-500): legs 2, 4
    drop out and leg 0 joins at random ticks, each hook touches its rung on a random share."""
    e = rng.normal(0.0, 0.006 * scale, (T, 6, 3))
    s_z = np.zeros((T, 6))
    s_z[:, [1, 3, 5]] = 1.0
    s_z[: rng.integers(250, 450), [2, 4]] = 0.5
    s_z[rng.integers(250, 450) :, 0] = 0.3
    share = rng.uniform(0.85, 1.0, 6) if method == "proposed" else rng.uniform(0.0, 0.1, 6)
    if method == "previous":
        share[[1, 3, 5]] = 1.0
    base: dict[str, Any] = {
        "method": method,
        "source": "test",
        "servo": "ideal",
        "period_s": DT,
        "lift_start": 200,
        "lift_end": 500,
        "weight_n": 25.5,
        "E": np.hypot(e[..., 0], e[..., 2]),
        "e": e,
        "s_z": s_z,
        "f_m": s_z,
        "touching": rng.random((T, 6)) < share,
        "force_n": rng.normal(0.0, 1.0, (T, 6, 3)) * rng.uniform(0.3, 3.0, (1, 6, 1)),
        "proxy": None,
        "fell": False,
        "rise_m": 0.3 + rng.normal(0.0, 0.01),
    }
    return PaperTrace(**(base | arrays))


def _report(seed: int) -> Any:
    rng = np.random.default_rng(seed)
    scale = rng.uniform(0.6, 1.2)
    return paper_report(_trace("proposed", rng, scale), _trace("previous", rng, 1.6 * scale))


@pytest.mark.parametrize("seed", range(16))
def test_a_numeric_row_passes_exactly_when_its_residual_is_within_one(seed: int) -> None:
    """The residual's tolerance is the row's: |r| <= 1 is the report's own verdict, for rows
    that pass and rows that fail (random runs of both kinds)."""
    report = _report(seed)
    res = residuals(report)
    assert {r.key for r in res} >= {"proposed.peak_E", "ratio_peak_E", "previous.equal_ez"}
    for r in res:
        assert r.passed is (abs(r.residual) <= 1.0), (r.key, r.ours, r.residual)
    passed, m = score(report)
    assert passed == sum(row.passed is True for row in report.rows)
    assert m == pytest.approx(sum(min(r.residual**2, MISS_CAP) for r in res))


def test_residual_signs_and_scales_are_ours_minus_the_paper_over_the_tolerance() -> None:
    rng = np.random.default_rng(0)
    E = np.zeros((T, 6))
    E[300, 3] = 0.025  # proposed peak E 25 mm: +5 mm over the paper's 20, 2 tolerances
    e = np.zeros((T, 6, 3))
    e[300, 3, 2] = -0.030  # previous peak e_z 30 mm: 5 mm under 35
    e[300, 1, 2] = e[300, 5, 2] = -0.024
    E_prev = np.zeros((T, 6))
    E_prev[300, 3] = 0.040  # previous peak E 40 mm: -2 tolerances
    s_z = np.zeros((T, 6))
    s_z[:, [1, 3, 5]] = 1.0
    touching = np.ones((T, 6), dtype=bool)
    touching[:60, 0] = False  # proposed: leg 0 touches 90 % of the ticks
    off = np.zeros((T, 6), dtype=bool)
    off[:, [1, 3, 5]] = True
    off[:60, 2] = True  # previous: leg 2 touches 10 %, twice the 5 % allowed
    prop = _trace("proposed", rng, E=E, touching=touching, s_z=s_z)
    prev = _trace("previous", rng, E=E_prev, e=e, s_z=s_z, touching=off)
    res = {r.key: r for r in residuals(paper_report(prop, prev))}
    assert res["proposed.peak_E"].delta == pytest.approx(5.0)
    assert res["proposed.peak_E"].residual == pytest.approx(5.0 / PLOT_MM)
    assert res["previous.peak_ez"].residual == pytest.approx(-2.0)
    assert res["previous.peak_E"].residual == pytest.approx(-2.0)
    # 25 / 30 = 0.833 against 20 / 35 = 0.571, whose interval reaches 22.5 / 32.5 = 0.692.
    ratio = res["ratio_peak_ez"]
    assert ratio.residual == pytest.approx((25 / 30 - 20 / 35) / (22.5 / 32.5 - 20 / 35))
    # 25 / 40 = 0.625 over 20 / 45, whose interval reaches 22.5 / 42.5.
    assert res["ratio_peak_E"].residual > 1.0
    assert res["proposed.contact"].residual == pytest.approx(-2.0)  # (0.90 - 1) / 0.05
    assert res["proposed.contact"].detail == "leg 0"
    assert res["previous.kept_off"].residual == pytest.approx(2.0)  # 0.10 / 0.05
    # RMS e_z of legs 1, 3, 5 over the lift: 24 / 30 of each other = 0.8, at the edge.
    assert res["previous.equal_ez"].residual == pytest.approx((0.8 - 1.0) / 0.2)
    # A time that never comes is infinitely far, and counts MISS_CAP in the miss.
    assert math.isinf(res["proposed.legs_2_4_drop"].residual)
    assert miss([res["proposed.legs_2_4_drop"]]) == MISS_CAP


def test_a_fall_is_infinitely_far_from_the_rise() -> None:
    rng = np.random.default_rng(1)
    prop = _trace("proposed", rng, fell=True, rise_m=0.3)
    res = {r.key: r for r in residuals(paper_report(prop, None))}
    assert math.isinf(res["proposed.rise"].residual)
    assert res["proposed.rise"].passed is False


def test_the_search_scores_every_point_of_a_two_point_grid() -> None:
    spec = SearchSpec.from_dict({"proposed": {"start_ramp": [0, 10]}, "previous": {"K3": 1.2}})
    calls: list[tuple[int, int]] = []
    result = run_search(spec, workers=1, duration_s=0.2, progress=lambda d, t: calls.append((d, t)))
    assert result.runs == 5 and calls[-1] == (5, 5) and not result.failed  # 2 defaults + 3
    assert len(result.points) == 2
    assert {p.proposed["start_ramp"] for p in result.points} == {"0", "10"}
    ranks = [(-p.passed, p.miss) for p in result.points]
    assert ranks == sorted(ranks)
    for p in [*result.points, result.defaults]:
        assert p.passed == sum(v is True for v in p.rows.values())
    text = search_markdown(result, spec)
    assert "The search's best" in text and "proposed.start_ramp=10" in text
    assert len(points_csv(result).splitlines()) == 1 + 1 + 2


def _fails(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert code == 2, (out, err)
    assert "Traceback" not in err and err.startswith("error: "), err
    return err


def test_bad_calibrate_input_exits_2_before_any_run(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert "cannot read" in _fails(capsys, "paper", "--calibrate", str(tmp_path / "no.toml"))
    bad = tmp_path / "bad.toml"
    bad.write_text("[proposed]\nK3 = [1.0]\n")  # the previous method's parameter
    assert "K3" in _fails(capsys, "paper", "--calibrate", str(bad))
    bad.write_text("[[shared]]\ncompliance_slope = [0]\n")
    assert "compliance slope 0" in _fails(capsys, "paper", "--calibrate", str(bad))
    bad.write_text("[grid]\nb1 = [0.5]\n")
    assert "unknown tables" in _fails(capsys, "paper", "--calibrate", str(bad))
    bad.write_text("[proposed\n")
    assert "not TOML" in _fails(capsys, "paper", "--calibrate", str(bad))
    assert "--set" in _fails(capsys, "paper", "--calibrate", str(bad), "--set", "b2=0")
    assert "--workers" in _fails(capsys, "paper", "--calibrate", str(bad), "--workers", "0")
    assert "--sim" in _fails(capsys, "paper", "--sim", "slope=3")
