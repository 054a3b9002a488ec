"""The paper's experiment, quantitatively: every claim of IV-C to IV-E beside our run of it.

:func:`paper_report` takes the paper-lift of the proposed method (IV-D) and of the previous one
(IV-E), as :class:`~asterisk_logs.analysis.paper_trace.PaperTrace`, and returns one
:class:`Row` per claim: the paper's value, ours, the tolerance and whether ours is within it.

Tolerances (the paper's numbers are read off its plots, :data:`TOLERANCES`):

* magnitudes: every error the paper gives is a multiple of 5 mm with "about" or "around"
  (5, 20, 35, 45 mm), i.e. read off Fig. 9/10 and rounded; each is taken as ±2.5 mm, half
  that step (:data:`PLOT_MM`);
* ratios of two such values: the interval those two ranges allow (20/35: 0.47 to 0.69);
* times: the text's "5 to 7 seconds" is a window read off the time axis; ±0.25 s (14 samples)
  is allowed on either side (:data:`PLOT_S`), and the 1, 3, 5-only span must last as long, so
  that the plot would show it;
* qualitative claims (equal errors, contact kept, the force premise) get the thresholds below,
  each with its reason.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from asterisk_logs.analysis import paper_metrics as pm
from asterisk_logs.analysis.paper_trace import PaperTrace

__all__ = [
    "CONTACT_MIN",
    "EQUAL_MIN",
    "LIGHT_SHARE",
    "PAPER",
    "PAPER_SWITCH_S",
    "PLOT_MM",
    "PLOT_S",
    "PREMISE_SPREAD_MAX",
    "RISE_MM",
    "TOLERANCES",
    "PaperReport",
    "Row",
    "paper_report",
]

#: IV-D: s_z2, s_z4 fall to 0 and s_z0 rises "at 5 to 7 seconds" [s].
PAPER_SWITCH_S = (5.0, 7.0)
#: What the paper reports (IV-D, IV-E) [mm].
PAPER: dict[str, float] = {
    "still_E_mm": 5.0,  # E1, E2, E4, E5 "converge around 5 mm" in the first 200 samples
    "proposed_peak_E_mm": 20.0,  # "the maximum error of proposed method (about 20 mm)"
    "previous_peak_ez_mm": 35.0,  # "the maximum error reached about 35 mm" (Fig. 10, e_z)
    "previous_peak_E_mm": 45.0,  # "E_i ... reached 45 mm"
    "rise_mm": 300.0,  # the body moves up to the next step, one rung spacing
}
#: Half the 5 mm step the paper's errors are rounded to [mm].
PLOT_MM = 2.5
#: Reading of the time axis [s] (about 14 samples of 17.6 ms).
PLOT_S = 0.25
#: The body must rise one rung spacing within this [mm]: the paper reports the step climbed,
#: not a measured rise; 10 mm is 3 % of l and well inside the hook's reach of its next rung.
RISE_MM = 10.0
#: Fig. 10's "the three position errors changed equally": the smallest of the three legs' RMS
#: e_z over the lift at least this share of the largest. The method aims the upper legs at
#: K3 = 1.2 times leg 3's error (a share of 1/1.2 = 0.83), so 0.8 admits the design ratio.
EQUAL_MIN = 0.8
#: IV-C: legs that cannot support "always contact with the rungs": each leg touches its rung
#: on at least this share of the run (0.05 admits chatter of a light touch).
CONTACT_MIN = 0.95
#: IV-C: "do not exert too much force": the 95th percentile of a non-supporting leg's force
#: while it touches stays under this share of a supporting leg's part of the weight (Mg/3).
LIGHT_SHARE = 0.25
#: IV-E.1: the previous method keeps legs 0, 2, 4 "from contacting with rungs": each touches
#: a rung on at most this share of the run.
OFF_MAX = 0.05
#: IV-B: "the same position errors mean the same forces" when compliances are equal: the legs'
#: stiffnesses |F|/E differ by at most this factor. 35/20 = 1.75 is the error ratio the paper
#: reads as a lower load; a larger spread between legs would let equal errors hide it.
PREMISE_SPREAD_MAX = PAPER["previous_peak_ez_mm"] / PAPER["proposed_peak_E_mm"]

#: The tolerance rules, as the report prints them.
TOLERANCES = {
    "magnitude": f"±{PLOT_MM:g} mm: the paper's errors are multiples of 5 mm read off its plots",
    "ratio": "the interval the two values' ±2.5 mm allow",
    "time": f"±{PLOT_S:g} s around the text's window: read off the time axis",
    "span": f"at least {PLOT_S:g} s inside that window, so the plot would show it",
    "rise": f"±{RISE_MM:g} mm of one rung spacing: the paper reports the step, not a rise",
    "equal": f"smallest/largest RMS e_z ≥ {EQUAL_MIN:g} (K3 = 1.2 alone gives 0.83)",
    "contact": f"every leg touches a rung on ≥ {CONTACT_MIN:.0%} of the ticks",
    "light": f"95th percentile ≤ {LIGHT_SHARE:g} × Mg/3 while not supporting",
    "off": f"each of legs 0, 2, 4 touches a rung on ≤ {OFF_MAX:.0%} of the ticks",
    "premise": f"legs' |F|/E within a factor {PREMISE_SPREAD_MAX:.2f} (35/20)",
}


@dataclass(frozen=True)
class Row:
    """One claim of the paper against our run: ``passed`` None when the runs cannot tell."""

    key: str
    method: str
    section: str
    claim: str
    paper: str
    ours: str
    tolerance: str
    passed: bool | None
    value: Any = None

    def __post_init__(self) -> None:
        # Plain Python values (numpy's bool_ and float64 compare and serialise differently).
        if self.passed is not None:
            object.__setattr__(self, "passed", bool(self.passed))
        object.__setattr__(self, "value", _plain(self.value))


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray | list | tuple):
        return [_plain(v) for v in value]
    return value


@dataclass(frozen=True)
class PaperReport:
    """The rows, and the per-leg tables behind them, of both methods."""

    rows: list[Row]
    traces: dict[str, PaperTrace]
    contact: dict[str, list[pm.ContactRow] | None] = field(default_factory=dict)
    premise: dict[str, Any] = field(default_factory=dict)

    @property
    def failed(self) -> list[Row]:
        """Rows whose value is outside its tolerance."""
        return [r for r in self.rows if r.passed is False]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: rows, tolerances, contact, force proxy and premise per method."""
        methods: dict[str, Any] = {}
        for name, tr in self.traces.items():
            prem = self.premise.get(name)
            contact = self.contact.get(name)
            methods[name] = {
                "source": tr.source,
                "servo": tr.servo,
                "ticks": tr.ticks,
                "fell": tr.fell,
                "rise_mm": None if tr.rise_m is None else tr.rise_m * 1e3,
                "contact": None if contact is None else [asdict(c) for c in contact],
                "force_proxy": tr.proxy,
                "premise": None
                if prem is None
                else {
                    "legs": [asdict(p) for p in prem[0]],
                    "spread": prem[1],
                    "one_k_relative_rms": prem[2],
                },
            }
        return {
            "rows": [asdict(r) for r in self.rows],
            "passed": sum(r.passed is True for r in self.rows),
            "failed": len(self.failed),
            "not_measured": sum(r.passed is None for r in self.rows),
            "tolerances": TOLERANCES,
            "methods": methods,
        }


def _within(x: float | None, centre: float, tol: float) -> bool | None:
    return None if x is None else bool(abs(x - centre) <= tol)


def _mm(x: float) -> str:
    return f"{x:.1f} mm"


def _t(x: float | None) -> str:
    return "never" if x is None else f"{x:.2f} s"


def _legs(legs: list[int]) -> str:
    return ", ".join(map(str, legs)) or "none"


def _rise_row(tr: PaperTrace) -> Row:
    rise = None if tr.rise_m is None else tr.rise_m * 1e3
    ok = None if rise is None else (not tr.fell and abs(rise - PAPER["rise_mm"]) <= RISE_MM)
    ours = ("fell; " if tr.fell else "held; ") + ("—" if rise is None else f"rose {_mm(rise)}")
    section = "IV-D" if tr.method == "proposed" else "IV-E.2"
    return Row(
        f"{tr.method}.rise", tr.method, section, "the body moves up to the next step",
        "300 mm, held", ours, TOLERANCES["rise"], ok, rise,
    )  # fmt: skip


def _proposed_rows(tr: PaperTrace) -> list[Row]:
    still = pm.still_errors_mm(tr)
    side = still[[1, 2, 4, 5]]
    window = (PAPER_SWITCH_S[0] - PLOT_S, PAPER_SWITCH_S[1] + PLOT_S)
    drop = [pm.first_change_s(tr, leg, to_support=False) for leg in (2, 4)]
    join = pm.first_change_s(tr, 0, to_support=True)
    span = pm.only_legs_span_s(tr, (1, 3, 5), window)
    start = pm.supporting_at(tr, 0)
    whole, lifted = pm.peak_error(tr), pm.peak_error(tr, tr.lift())
    in_window = [t is not None and window[0] <= t <= window[1] for t in drop]
    win = f"{window[0]:g}–{window[1]:g} s"
    return [
        _rise_row(tr),
        Row(
            "proposed.start_support", "proposed", "IV-D",
            "s_z > 0 for legs 1–5 at the initial posture", "1, 2, 3, 4, 5",
            _legs(start), "the same legs", start == [1, 2, 3, 4, 5], start,
        ),
        Row(
            "proposed.still_E", "proposed", "IV-D, Fig. 9",
            "E1, E2, E4, E5 converge around 5 mm in the first 200 samples", "≈ 5 mm each",
            " / ".join(f"{v:.1f}" for v in side) + " mm",
            TOLERANCES["magnitude"].replace(":", " on each leg:", 1),
            bool(np.all(np.abs(side - PAPER["still_E_mm"]) <= PLOT_MM)), side.tolist(),
        ),
        Row(
            "proposed.still_E3_largest", "proposed", "IV-D, Fig. 9",
            "E3 is the largest (only leg 3 supports f_x2)", "E3 largest",
            f"E3 {still[3]:.1f} mm; next E{int(np.argsort(still)[-2])} "
            f"{np.sort(still)[-2]:.1f} mm", "E3 the largest",
            bool(np.argmax(still) == 3), still.tolist(),
        ),
        Row(
            "proposed.legs_2_4_drop", "proposed", "IV-D, Fig. 9",
            "s_z2, s_z4 fall to 0 at 5 to 7 s", "5–7 s",
            f"{_t(drop[0])}, {_t(drop[1])}", f"in {win}", all(in_window), drop,
        ),
        Row(
            "proposed.leg_0_joins", "proposed", "IV-D, Fig. 9",
            "s_z0 rises above 0 at 5 to 7 s", "5–7 s", _t(join), f"in {win}",
            join is not None and window[0] <= join <= window[1], join,
        ),
        Row(
            "proposed.only_1_3_5", "proposed", "IV-D, Fig. 9",
            "a span where only legs 1, 3, 5 support", "exists, at 5–7 s",
            f"{span:.2f} s (in {win})", TOLERANCES["span"], span >= PLOT_S, span,
        ),
        Row(
            "proposed.peak_E", "proposed", "IV-E.2, Fig. 9",
            "maximum error of the proposed method", "about 20 mm",
            f"{_mm(whole.mm)} (leg {whole.leg}, {whole.tick * tr.period_s:.2f} s)",
            TOLERANCES["magnitude"], _within(whole.mm, PAPER["proposed_peak_E_mm"], PLOT_MM),
            whole.mm,
        ),
        Row(
            "proposed.peak_E_lift", "proposed", "IV-E.2, Fig. 9",
            "maximum error of the proposed method, during the lift", "about 20 mm",
            f"{_mm(lifted.mm)} (leg {lifted.leg}, {lifted.tick * tr.period_s:.2f} s)",
            TOLERANCES["magnitude"], _within(lifted.mm, PAPER["proposed_peak_E_mm"], PLOT_MM),
            lifted.mm,
        ),
    ]  # fmt: skip


def _previous_rows(tr: PaperTrace) -> list[Row]:
    rms, share = pm.equal_share(tr)
    ez = pm.peak_ez(tr, legs=(1, 3, 5))
    E = pm.peak_error(tr)
    return [
        _rise_row(tr),
        Row(
            "previous.equal_ez", "previous", "IV-E.2, Fig. 10",
            "e_z of legs 1, 3, 5 change equally", "equal",
            f"RMS {' / '.join(f'{v:.1f}' for v in rms)} mm (legs 1/3/5): {share:.2f}",
            TOLERANCES["equal"], share >= EQUAL_MIN, share,
        ),
        Row(
            "previous.peak_ez", "previous", "IV-E.2, Fig. 10",
            "maximum error (e_z of the supporting legs)", "about 35 mm",
            f"{_mm(ez.mm)} (leg {ez.leg}, {ez.tick * tr.period_s:.2f} s)",
            TOLERANCES["magnitude"], _within(ez.mm, PAPER["previous_peak_ez_mm"], PLOT_MM),
            ez.mm,
        ),
        Row(
            "previous.peak_E", "previous", "IV-E.2",
            "E reaches 45 mm (x errors left uncontrolled)", "45 mm",
            f"{_mm(E.mm)} (leg {E.leg}, {E.tick * tr.period_s:.2f} s)",
            TOLERANCES["magnitude"], _within(E.mm, PAPER["previous_peak_E_mm"], PLOT_MM), E.mm,
        ),
    ]  # fmt: skip


def _ratio_rows(prop: PaperTrace, prev: PaperTrace) -> list[Row]:
    ours = pm.peak_error(prop).mm
    rows = []
    for key, what, other in (
        ("ratio_peak_ez", "previous peak e_z", pm.peak_ez(prev, legs=(1, 3, 5)).mm),
        ("ratio_peak_E", "previous peak E", pm.peak_error(prev).mm),
    ):
        a = PAPER["proposed_peak_E_mm"]
        b = PAPER["previous_peak_ez_mm" if key == "ratio_peak_ez" else "previous_peak_E_mm"]
        lo, hi = (a - PLOT_MM) / (b + PLOT_MM), (a + PLOT_MM) / (b - PLOT_MM)
        r = ours / other if other > 0 else float("inf")
        rows.append(
            Row(
                key, "both", "IV-E.2",
                f"proposed peak E / {what}: the proposed error is \"quite\" smaller",
                f"{a:g}/{b:g} = {a / b:.2f}", f"{ours:.1f}/{other:.1f} = {r:.2f}",
                f"{lo:.2f}–{hi:.2f} ({TOLERANCES['ratio']})", lo <= r <= hi, r,
            )
        )  # fmt: skip
    return rows


def _contact_rows(tr: PaperTrace, table: list[pm.ContactRow] | None) -> list[Row]:
    if tr.method == "previous":
        if table is None:
            return [_unmeasured("previous.kept_off", tr.method, "IV-E.1", "legs 0, 2, 4 off")]
        off = [table[leg].touching for leg in (0, 2, 4)]
        return [
            Row(
                "previous.kept_off", "previous", "IV-E.1",
                "legs 0, 2, 4 are kept from contacting with rungs", "not touching",
                "touching " + " / ".join(f"{v:.0%}" for v in off) + " of the ticks (legs 0/2/4)",
                TOLERANCES["off"], max(off) <= OFF_MAX, off,
            )
        ]  # fmt: skip
    if table is None:
        return [
            _unmeasured("proposed.contact", tr.method, "IV-C", "contact kept"),
            _unmeasured("proposed.light", tr.method, "IV-C", "light contact"),
        ]
    fractions = [c.touching for c in table]
    worst = int(np.argmin(fractions))
    light = [c.free_force_p95_n for c in table if c.free_force_p95_n is not None]
    limit = LIGHT_SHARE * tr.weight_n / 3
    p95 = max(light) if light else None
    return [
        Row(
            "proposed.contact", "proposed", "IV-C",
            "legs that cannot support always contact with the rungs", "always",
            f"least: leg {worst} {fractions[worst]:.0%} of the ticks "
            f"(all: {' / '.join(f'{v:.0%}' for v in fractions)})",
            TOLERANCES["contact"], min(fractions) >= CONTACT_MIN, fractions,
        ),
        Row(
            "proposed.light", "proposed", "IV-C",
            "... and do not exert too much force on them", "light",
            "—" if p95 is None else f"{p95:.1f} N (limit {limit:.1f} N)",
            TOLERANCES["light"], None if p95 is None else p95 <= limit, p95,
        ),
    ]  # fmt: skip


def _premise_row(tr: PaperTrace, prem: Any) -> Row:
    key = f"{tr.method}.premise"
    claim = "same compliance: the same position error means the same force"
    if prem is None or prem[1] is None:
        return _unmeasured(key, tr.method, "IV-B", claim)
    rows, spread, one_k = prem
    ks = " / ".join("—" if r.k_n_per_mm is None else f"{r.k_n_per_mm:.2f}" for r in rows)
    return Row(
        key, tr.method, "IV-B", claim, "one |F|/E for every leg",
        f"|F|/E {ks} N/mm (legs 0–5): spread {spread:.2f}; one k for all: {one_k:.0%} RMS error",
        TOLERANCES["premise"], spread <= PREMISE_SPREAD_MAX, spread,
    )  # fmt: skip


def _unmeasured(key: str, method: str, section: str, claim: str) -> Row:
    return Row(key, method, section, claim, "—", "needs simulator truth", "—", None)


def paper_report(proposed: PaperTrace | None, previous: PaperTrace | None) -> PaperReport:
    """Every row of the reproduction for the runs given (a missing run's rows are left out)."""
    traces = {t.method: t for t in (proposed, previous) if t is not None}
    rows: list[Row] = []
    contact: dict[str, list[pm.ContactRow] | None] = {}
    premises: dict[str, Any] = {}
    if proposed is not None:
        rows += _proposed_rows(proposed)
    if previous is not None:
        rows += _previous_rows(previous)
    if proposed is not None and previous is not None:
        rows += _ratio_rows(proposed, previous)
    for tr in traces.values():
        contact[tr.method] = pm.contact_table(tr)
        rows += _contact_rows(tr, contact[tr.method])
    for tr in traces.values():
        premises[tr.method] = pm.premise(tr)
        rows.append(_premise_row(tr, premises[tr.method]))
    return PaperReport(rows, traces, contact, premises)
