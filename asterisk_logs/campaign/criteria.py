"""The climb criteria of docs/gait.md: whether a climb passed, and the first criterion it missed.

A climb passes when it did not fall, its gait finished after every rung, the body rose
``rungs`` rung spacings (within :data:`RISE_TOLERANCE_M`), every hook was seated in its U on
the right rung at each lift's start (simulator truth) and no servo was at stall for more than
:data:`STALL_SHARE_MAX` of the ticks. The summary is ``asterisk sim climb --json``'s or a
campaign catalogue's row (the same keys: ``fell``, ``stop_reason``, ``gait_stop``,
``rungs_climbed``, ``rise_m``, ``hooks_seated_right``, ``saturated_servo_max_fraction``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from asterisk_logs.campaign.errors import CampaignError

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "CRITERIA",
    "NOMINAL_TARGET",
    "PERTURBED_TARGET",
    "RISE_TOLERANCE_M",
    "STALL_SHARE_MAX",
    "Miss",
    "catalogue_climbs",
    "climb_miss",
]

#: How far the true rise may be from ``rungs`` x the rung spacing [m].
RISE_TOLERANCE_M = 0.02
#: Largest share of ticks any one servo may spend at stall.
STALL_SHARE_MAX = 0.05
#: Pass rates wanted: every nominal climb, and 95 % of the perturbed (seeded) ones.
NOMINAL_TARGET = 1.0
PERTURBED_TARGET = 0.95

#: Criterion name -> what missing it means (the failures table's words).
CRITERIA = {
    "failed": "the run did not finish (an error)",
    "fell": "fell",
    "gait": "the gait stopped before the last rung",
    "rise": f"the body did not rise rungs x l (within {RISE_TOLERANCE_M * 1e3:.0f} mm)",
    "hooks": "a hook not seated in its U on the right rung",
    "stall": f"a servo at stall for more than {STALL_SHARE_MAX * 100:.0f} % of ticks",
}


@dataclass(frozen=True)
class Miss:
    """The first criterion a climb missed (a key of :data:`CRITERIA`) and what it measured."""

    criterion: str
    detail: str

    def __post_init__(self) -> None:
        if self.criterion not in CRITERIA:
            raise ValueError(f"unknown criterion {self.criterion!r}: one of {sorted(CRITERIA)}")

    def __str__(self) -> str:
        return self.detail


def _plain(value: Any) -> Any:
    """A summary value as a plain Python value (a catalogue's NaN or NA as None)."""
    if hasattr(value, "item") and not isinstance(value, str | bytes):
        value = value.item()
    if isinstance(value, float) and math.isnan(value):
        return None
    if value is not None and type(value).__name__ in {"NAType", "NaTType"}:
        return None
    return value


def _count(value: Any) -> Any:
    """A count read from a float column (3.0) as an int."""
    return int(value) if isinstance(value, float) and value.is_integer() else value


def climb_miss(summary: Mapping[str, Any], spacing_m: float, rungs: int) -> Miss | None:
    """None if the climb of ``rungs`` rungs ``spacing_m`` apart meets every criterion (module
    docstring), else the first it misses; a catalogue row whose status is not ``done`` misses
    ``failed``."""
    s = {k: _plain(v) for k, v in summary.items()}
    status = s.get("status", "done")
    if status != "done":
        return Miss("failed", str(s.get("error") or status))
    if s.get("fell"):
        return Miss("fell", f"fell ({s.get('stop_reason')})")
    climbed = _count(s.get("rungs_climbed"))
    if s.get("gait_stop") != "done" or climbed != rungs:
        return Miss("gait", f"{climbed} rung(s): {s.get('gait_stop')}")
    rise = s.get("rise_m")
    if rise is None or abs(float(rise) - rungs * spacing_m) > RISE_TOLERANCE_M:
        shown = "?" if rise is None else f"{float(rise):.3f}"
        return Miss("rise", f"rose {shown} m of {rungs * spacing_m:.3f}")
    if s.get("hooks_seated_right") is not True:
        return Miss("hooks", CRITERIA["hooks"])
    stall = s.get("saturated_servo_max_fraction")
    if stall is None or float(stall) > STALL_SHARE_MAX:
        shown = "?" if stall is None else f"{float(stall) * 100:.1f}"
        return Miss("stall", f"a servo at stall {shown} % of ticks")
    return None


def catalogue_climbs(frame: pd.DataFrame) -> list[dict[str, Any]]:
    """A campaign catalogue's climbs as plain rows (a missing value is None), each with its
    verdict under ``miss`` (None, or the first :class:`Miss`); :class:`CampaignError` when the
    catalogue has no climbs or a climb lacks its spacing or rung count."""
    from asterisk_logs.campaign.catalogue import missing  # noqa: PLC0415 (pandas)

    if "scenario" not in frame.columns:
        raise CampaignError("the catalogue has no run campaign's rows (no scenario column)")
    out = []
    for record in frame[frame["scenario"] == "climb"].to_dict(orient="records"):
        row = {str(k): (None if missing(v) else v) for k, v in record.items()}
        l_mm, rungs = row.get("l_mm"), row.get("rungs")
        if l_mm is None or rungs is None:
            raise CampaignError(f"climb {row.get('run_id')} has no l_mm or rungs")
        row["miss"] = climb_miss(row, float(l_mm) / 1000.0, int(rungs))
        out.append(row)
    if not out:
        raise CampaignError(
            "the catalogue has no climbs (give the folder of campaigns/robustness.toml)"
        )
    return out
