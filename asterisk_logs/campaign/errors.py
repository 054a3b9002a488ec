"""The campaign's own error: a spec, a folder or a query the engine cannot use."""

from __future__ import annotations

from asterisk_logs.errors import AsteriskError

__all__ = ["CampaignError"]


class CampaignError(AsteriskError):
    """A campaign spec, output folder, catalogue or query that cannot be used as given."""
