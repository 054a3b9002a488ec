"""Campaigns: many runs and many replays on Dask, and the catalogue of their results.

From Python (a notebook)::

    from asterisk_logs.campaign import CampaignSpec, run_campaign, runs

    spec = CampaignSpec.from_dict({"base": {"scenario": "paper-lift"},
                                   "grid": {"K1z": [0.05, 0.1, 0.2]}})
    result = run_campaign(spec, "gain-sweep", workers=2)
    frame = runs("gain-sweep", where="status == 'done'")

``asterisk sweep`` and ``asterisk runs`` are the same functions from the command line
(docs/campaigns.md).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from asterisk_logs.campaign.catalogue import query, read_catalogue
from asterisk_logs.campaign.compare import divergences, plot_metric, regressions
from asterisk_logs.campaign.engine import CampaignResult, Progress, run_campaign
from asterisk_logs.campaign.errors import CampaignError
from asterisk_logs.campaign.jobs import Job
from asterisk_logs.campaign.spec import AXES, CampaignSpec

__all__ = [
    "AXES",
    "CampaignError",
    "CampaignResult",
    "CampaignSpec",
    "Job",
    "Progress",
    "divergences",
    "plot_metric",
    "regressions",
    "run_campaign",
    "runs",
]


def runs(folder: str | Path, where: str | None = None) -> pd.DataFrame:
    """The catalogue of a campaign folder, the rows where ``where`` holds (pandas query)."""
    return query(read_catalogue(folder), where)
